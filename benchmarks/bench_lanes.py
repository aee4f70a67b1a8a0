"""Lock-step lanes across designs (``featherstar.feather.lanes``) against the scalar kernels.

Prints, in one process: the 384-design paper grid (bench_feather.paper_grid, 10 cycles, auto
integrator) on all threads with the scalar kernels (``LANES = "off"``) and with the lanes at
widths 8, 16 and 32, each with its worst error against the tight RK4 reference (read from
--reference-cache if it exists, else computed at dt / 4 and written there); p* (40 x 120 mm,
0.1 / 0.5 / 0 s, N = 10, 10 cycles) on one core (one design: the scalar kernel either way); and
the fraction of the machine's peak floating-point rate the grid reaches: floating-point
operations per step counted from the lane kernels' source (``flops_per_step``: every +, -, *, /,
unary minus, abs and sqrt in their loops, times the loops' trip counts; a multiply-add counts
2), times the grid's steps, over its time, against cores x clock x 16 (AVX2: two 4-double FMA
units, 2 flops each). Times are the best of a few repeats; CPU times are given too, as the
machine may be shared.

    .venv/bin/python benchmarks/bench_lanes.py [--reference-cache /tmp/gridref_quick.npy]
"""

from __future__ import annotations

import argparse
import ast
import inspect
import os
import sys
import textwrap
import time
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from bench_feather import paper_grid  # noqa: E402

from featherstar.feather import FeatherParams, simulate  # noqa: E402
from featherstar.feather import lanes, lanes_rhs  # noqa: E402
from featherstar.integrate import sincos  # noqa: E402
from featherstar.stroke import Stroke  # noqa: E402

SIM = sys.modules["featherstar.feather.simulate"]
_INLINE = {"_drag": lanes_rhs._drag, "_speed_coef": lanes_rhs._speed_coef, "sincos": sincos.sincos}


def _ops(node: ast.AST) -> int:
    """Floating-point operations written in ``node`` (inline helpers' bodies included)."""
    count = 0
    for sub in ast.walk(node):
        if isinstance(sub, (ast.BinOp, ast.AugAssign)) and not isinstance(getattr(sub, "op", None), ast.BitAnd):
            count += 1
        elif isinstance(sub, ast.UnaryOp) and isinstance(sub.op, ast.USub):
            count += 1
        elif isinstance(sub, ast.Call):
            name = getattr(sub.func, "attr", None) or getattr(sub.func, "id", None)
            if name in ("sqrt", "abs", "floor"):
                count += 1
            elif name in _INLINE:
                count += _function_ops(_INLINE[name])
    return count


def _function_ops(fn) -> int:
    tree = ast.parse(textwrap.dedent(inspect.getsource(fn.py_func)))
    return sum(_ops(stmt) for stmt in tree.body[0].body)


def _loop_flops(fn, n: int) -> int:
    """Operations of ``fn``'s lane loops per lane: a loop over bodies (range(n), range(n - 1, ...),
    range(1, n)) counts n times, a loop over the lanes alone once; index arithmetic is left out
    (only the innermost loops' bodies count)."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(fn.py_func)))
    total = 0

    def visit(node, mult):
        nonlocal total
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.For):
                src = ast.unparse(child.iter)
                if "lanes" in src or "shape[1]" in src:
                    total += mult * sum(_ops(s) for s in child.body)
                    continue
                visit(child, mult * (n if "n" in src or "rows" in src else 1))
            else:
                visit(child, mult)

    visit(tree.body[0], 1)
    return total


def flops_per_step(n: int, method: int) -> tuple[int, int]:
    """(flops per lane per step, flops per right-hand side) of the lane kernels at n bodies."""
    gf = (_loop_flops(lanes_rhs._generalised_forces_lanes_rows, n) + _loop_flops(lanes_rhs.root_motion_lanes, n)
          + (n + 2) * _function_ops(sincos.sincos))
    rhs = (gf + _loop_flops(lanes_rhs._mass_inward_lanes_rows, n)
           + _loop_flops(lanes_rhs._rhs_outward_lanes_rows, n))
    nstate = 2 * n + 2
    if method == lanes.METHOD_RK4:
        return 4 * rhs + 3 * 3 * nstate + 8 * nstate, rhs
    solves = _loop_flops(lanes_rhs._w_solve_lanes_rows, n)
    prep = gf + 2 * n + _loop_flops(lanes_rhs._mass_inward_lanes_rows, n) + _loop_flops(
        lanes_rhs._mass_outward_lanes_rows, n)
    factor = _loop_flops(lanes_rhs._chain_factor_lanes_rows, n)
    combos = nstate * (3 + 2 * (2 + 4 + 6) + 5 + 8)
    return 4 * rhs + prep + factor + 4 * solves + combos, rhs


def clock_ghz() -> tuple[float, str]:
    """The cores' clock [GHz] and where it was read."""
    try:
        mhz = [float(line.split(":")[1]) for line in Path("/proc/cpuinfo").read_text().splitlines()
               if line.startswith("cpu MHz")]
        if mhz:
            return max(mhz) / 1e3, "/proc/cpuinfo 'cpu MHz' (the nominal clock a VM reports; boost would be higher)"
    except OSError:
        pass
    return 3.0, "assumed"


def best(fn, repeats):
    times, cpus, out = [], [], None
    for _ in range(repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return min(times), min(cpus), out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reference-cache", type=Path, default=Path("/tmp/gridref_quick.npy"))
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    threads = numba.get_num_threads()
    ghz, source = clock_ghz()
    cores = os.cpu_count() or 1
    print(f"machine: {cores} cores, {threads} threads, clock {ghz:.3f} GHz from {source}; peak "
          f"{cores} x {ghz:.2f} GHz x 16 = {cores * ghz * 16:.1f} GFLOP/s (one core {ghz * 16:.1f}); load average "
          f"{os.getloadavg()[0]:.2f}")
    feathers, strokes = paper_grid()
    default_lanes = SIM.LANES
    t0 = time.perf_counter()
    for mode in ("off", "on"):
        SIM.LANES = mode
        simulate(feathers[:40], strokes[:40], cycles=1)
    print(f"compile or load: {time.perf_counter() - t0:.1f} s (excluded)")
    if args.reference_cache.exists():
        ref, what = np.load(args.reference_cache), f"read from {args.reference_cache}"
    else:
        ref = simulate(feathers, strokes, cycles=10, dt_scale=0.25, integrator="rk4",
                       samples_per_cycle=4).mean_thrust.values
        np.save(args.reference_cache, ref)
        what = f"RK4 at dt / 4, written to {args.reference_cache}"
    big = np.abs(ref) > 0.05 * np.abs(ref).max()

    print(f"\npaper grid: 384 designs x 10 cycles, auto, one batch on {threads} threads; reference {what}")
    results = {}
    for label, mode, width in (("scalar", "off", 16), ("lanes 8", "on", 8), ("lanes 16", "on", 16),
                               ("lanes 32", "on", 32)):
        SIM.LANES = mode
        saved, lanes.DEFAULT_WIDTH = lanes.DEFAULT_WIDTH, width  # the most per group: group_width
        try:
            wall, cpu, grid = best(lambda: simulate(feathers, strokes, cycles=10), args.repeats)
        finally:
            lanes.DEFAULT_WIDTH = saved
        worst = (np.abs(grid.mean_thrust.values - ref) / np.abs(ref))[big].max()
        results[label] = (wall, cpu, grid)
        print(f"  {label:9s} wall {wall:6.2f} s  CPU {cpu:6.2f} s  worst {worst * 100:.3f} % (target 0.2 %)  "
              f"steps {int(grid.steps.sum())}")
    base = results["scalar"]
    for label, (wall, cpu, grid) in results.items():
        if label != "scalar":
            diff = np.abs(grid.mean_thrust.values - base[2].mean_thrust.values).max() / np.abs(
                base[2].mean_thrust.values).max()
            print(f"  {label}: {base[0] / wall:.2f}x the scalar wall time, {base[1] / cpu:.2f}x its CPU time; "
                  f"mean thrust within {diff:.1e} of the scalar's (relative to the largest); target grid <= 2.5 s")
    SIM.LANES = default_lanes

    label = min((k for k in results if k != "scalar"), key=lambda k: results[k][0])
    wall, cpu, grid = results[label]
    n = 10
    methods = grid.integrator.values
    steps = grid.steps.values
    flops = 0.0
    for name, code in (("rk4", lanes.METHOD_RK4), ("rosw", lanes.METHOD_ROSW)):
        per_step, per_rhs = flops_per_step(n, code)
        flops += per_step * float(steps[methods == name].sum())
        print(f"  counted: {per_step} flops per step per design with {name} ({per_rhs} per right-hand side) at N = {n}")
    rate = flops / wall / 1e9
    rate_cpu = flops / cpu / 1e9
    print(f"  {label}: {flops / 1e9:.1f} GFLOP in {wall:.2f} s = {rate:.2f} GFLOP/s = "
          f"{rate / (cores * ghz * 16) * 100:.1f} % of the {cores * ghz * 16:.0f} GFLOP/s peak "
          f"(per CPU second: {rate_cpu:.2f} GFLOP/s, {rate_cpu / (ghz * 16) * 100:.1f} % of one core's peak)")

    numba.set_num_threads(1)
    feather, stroke = FeatherParams(0.040, 0.120), Stroke.from_deg(0.1, 0.5, 0.0)
    print("\np* = [40 mm, 120 mm, 0.1 s, 0.5 s, 0 s], N = 10, 10 cycles, one core (one design: scalar kernel)")
    for integ in ("rk4", "rosw", "auto"):
        simulate(feather, stroke, cycles=1, integrator=integ)
        wall, cpu, ds = best(lambda: simulate(feather, stroke, cycles=10, integrator=integ), 5)
        print(f"  {integ:5s} {wall * 1e3:7.1f} ms (CPU {cpu * 1e3:.1f} ms), {int(ds.steps)} steps, "
              f"{float(ds.mean_thrust) * 1e3:.4f} mN (target 10 ms)")
    numba.set_num_threads(threads)


if __name__ == "__main__":
    main()
