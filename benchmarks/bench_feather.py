"""Speed of the feather simulator against the hand-written baseline, in one process.

Prints, for p* = [40 mm, 120 mm, 0.1 s, 0.5 s, 0 s] and 10 cycles, on one core: wall time per
design with RK4, with ROS34PW2 (the linearly implicit Rosenbrock-W method) at its fixed accuracy
step (the default) and under error control (``ADAPTIVE_TOLERANCE``) at N = 10, 20, 40, their
ratios to RK4 and the issue's targets; at N = 10 against scipy.integrate.solve_ivp (LSODA) on a
NumPy right-hand side of the same equations; then the whole 384-design paper grid as one batch
on all cores with RK4, ROS34PW2 (fixed and error-controlled) and auto (the default), each against
a tight RK4 run (time step / 8), and their ratio to RK4. Compilation is timed apart (first calls).
Times are the best of a few repeats (the machine may be shared); ratios are same-process.

    .venv/bin/python benchmarks/bench_feather.py [--quick] [--reference-cache FILE.npy]
"""

from __future__ import annotations

import argparse
import itertools
import os
import sys
import time
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from feather_numpy_baseline import solve_baseline  # noqa: E402

from featherstar.feather import FeatherParams, simulate  # noqa: E402
from featherstar.stroke import Stroke  # noqa: E402
from timing import best_of


def paper_grid():
    feathers, strokes = [], []
    for w, l in itertools.product(range(15, 51, 5), (80, 100, 120, 140)):
        for rise, fall, hold in itertools.product((0.1, 0.5), (0.5, 1.0), (0.0, 0.5, 1.0)):
            feathers.append(FeatherParams.from_mm(w, l))
            strokes.append(Stroke.from_deg(rise, fall, hold))
    return feathers, strokes


SIM = sys.modules["featherstar.feather.simulate"]


def with_tolerance(tol, fn):
    """fn() with ROS34PW2's step-size control at tolerance tol (0: its fixed accuracy steps)."""
    saved = SIM.ROSW_TOLERANCE
    SIM.ROSW_TOLERANCE = tol
    try:
        return fn()
    finally:
        SIM.ROSW_TOLERANCE = saved


#: Best CPU time [s] of this process in the last per_design call (less disturbed than the wall
#: time by other jobs on a shared machine: what a quiet core would take, about).
LAST_CPU = [0.0]


def per_design(feather, stroke, cycles, integrator, repeats=5, tol=0.0):
    """(best wall time [s], Dataset) of one design on one core; its best CPU time in LAST_CPU."""
    def run():
        c0 = time.process_time()
        out = simulate(feather, stroke, cycles=cycles, integrator=integrator)
        LAST_CPU[0] = min(LAST_CPU[0], time.process_time() - c0)
        return out

    LAST_CPU[0] = float("inf")
    return with_tolerance(tol, lambda: best_of(run, repeats))


def grid_accuracy(label, grid, ref, strokes, feathers, seconds):
    a, b = grid.mean_thrust.values, ref
    big = np.abs(b) > 0.05 * np.abs(b).max()
    rel_all = np.abs(a - b) / np.abs(b)
    rel = rel_all[big]
    worst = int(np.argmax(rel_all * big))
    print(f"  {label:28s} wall {seconds:6.2f} s, {int(grid.steps.sum()):8d} steps, max {rel.max() * 100:.3f} % over "
          f"the {big.sum()} designs above 5 % of the best, median {np.median(rel) * 100:.4f} %; worst "
          f"{strokes[worst].rise:.1f}/{strokes[worst].fall:.1f}/{strokes[worst].hold:.1f} s on "
          f"{feathers[worst].width * 1e3:.0f} x {feathers[worst].length * 1e3:.0f} mm")
    return rel.max()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="3 cycles for the LSODA baseline and a dt/4 grid reference instead of dt/8")
    parser.add_argument("--reference-cache", type=Path, default=None,
                        help="a .npy file for the grid's tight reference thrusts: read if it exists, else written")
    args = parser.parse_args()
    cycles = 10
    feather = FeatherParams(0.040, 0.120)
    stroke = Stroke.from_deg(0.1, 0.5, 0.0)
    simulated = cycles * stroke.period
    adaptive = SIM.ADAPTIVE_TOLERANCE
    print(f"machine: {os.cpu_count()} cores, numba {numba.__version__}, threads {numba.get_num_threads()}, "
          f"load average {os.getloadavg()[0]:.2f}")

    t0 = time.perf_counter()
    for name in ("rk4", "rosw"):
        simulate(FeatherParams(0.04, 0.12, elements=4), stroke, cycles=1, integrator=name)
    print(f"compile or load from the cache: {time.perf_counter() - t0:.1f} s (excluded below)")
    numba.set_num_threads(1)
    t_kernel, ds = per_design(feather, stroke, cycles, "rk4")
    t_rosw, ds_rosw = per_design(feather, stroke, cycles, "rosw")
    t_auto, ds_auto = per_design(feather, stroke, cycles, "auto")
    print("\np* = [40 mm, 120 mm, 0.1 s, 0.5 s, 0 s], 10 cycles (6 s simulated), one core, best of 3 "
          f"(ROS34PW2 fixed step; 'ctrl' under error control at tolerance {adaptive:g})")
    print(f"  {'N':>3s} {'RK4 ms':>8s} {'dt ms':>6s} {'ROSW ms':>8s} {'dt ms':>6s} {'ratio':>6s} {'ctrl ms':>8s} "
          f"{'steps':>6s} {'ratio':>6s} {'auto':>5s} {'RK4 mN':>9s} {'ROSW mN':>9s} {'diff %':>7s} {'ctrl %':>7s} "
          f"{'target':>7s}")
    targets = {20: 50.0, 40: 150.0}
    cpu = {}
    for n in (10, 20, 40):
        f = FeatherParams(0.040, 0.120, elements=n)
        ta, a = per_design(f, stroke, cycles, "rk4", repeats=1 if n == 40 else 3)
        ca = LAST_CPU[0]
        tb, b = per_design(f, stroke, cycles, "rosw", repeats=3)
        cb = LAST_CPU[0]
        tc, c = per_design(f, stroke, cycles, "rosw", repeats=3, tol=adaptive)
        cpu[n] = (ca, cb)
        ref = float(a.mean_thrust)
        target = f"{targets[n]:.0f} ms" if n in targets else ""
        print(f"  {n:3d} {ta * 1e3:8.1f} {float(a.time_step) * 1e3:6.3f} {tb * 1e3:8.1f} "
              f"{float(b.time_step) * 1e3:6.3f} {ta / tb:6.2f} {tc * 1e3:8.1f} {int(c.steps):6d} {ta / tc:6.2f} "
              f"{str(simulate(f, stroke, cycles=1).integrator.values):>5s} "
              f"{ref * 1e3:9.4f} {float(b.mean_thrust) * 1e3:9.4f} "
              f"{(float(b.mean_thrust) / ref - 1) * 100:7.3f} {(float(c.mean_thrust) / ref - 1) * 100:7.3f} "
              f"{target:>7s}")
    print("  CPU time of this process (best of the same runs): " + "; ".join(
        f"N = {n} RK4 {ca * 1e3:.1f} ms, ROSW {cb * 1e3:.1f} ms ({ca / cb:.2f}x)" for n, (ca, cb) in cpu.items()))
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    base_cycles = 3 if args.quick else cycles
    t0 = time.perf_counter()
    base_means, nfev = solve_baseline(feather, stroke, cycles=base_cycles)
    t_base = (time.perf_counter() - t0) * cycles / base_cycles
    print(f"\n  N = 10: RK4 kernel (dt {float(ds.time_step) * 1e3:.2f} ms) {t_kernel * 1e3:.2f} ms/design, "
          f"{simulated / t_kernel:.0f} simulated s per wall s, {float(ds.mean_thrust) * 1e3:.4f} mN; ROS34PW2 "
          f"(dt {float(ds_rosw.time_step) * 1e3:.2f} ms) {t_rosw * 1e3:.2f} ms ({t_kernel / t_rosw:.2f}x RK4), "
          f"{float(ds_rosw.mean_thrust) * 1e3:.4f} mN; auto ({str(ds_auto.integrator.values)}) {t_auto * 1e3:.2f} ms")
    print(f"  baseline solve_ivp LSODA + NumPy RHS ({nfev} RHS calls{' for 3 cycles' if args.quick else ''}): "
          f"{t_base * 1e3:8.0f} ms/design, {simulated / t_base:9.2f} simulated s per wall s, "
          f"cycle {base_cycles} mean thrust {base_means[-1] * 1e3:.4f} mN; speed-up of the RK4 kernel "
          f"{t_base / t_kernel:.0f}x (target >= 100x)")

    feathers, strokes = paper_grid()
    total_sim = cycles * sum(s.period for s in strokes)
    scale = 0.25 if args.quick else 0.125
    cache = args.reference_cache
    if cache is not None and cache.exists():
        tight = np.load(cache)
        t_tight = float("nan")
    else:
        t0 = time.perf_counter()
        tight = simulate(feathers, strokes, cycles=cycles, dt_scale=scale, integrator="rk4",
                         samples_per_cycle=4).mean_thrust.values
        t_tight = time.perf_counter() - t0
        if cache is not None:
            np.save(cache, tight)
    source = f"read from {cache}" if np.isnan(t_tight) else f"RK4 at dt x {scale}, {t_tight:.0f} s"
    print(f"\npaper grid: 384 designs x 10 cycles ({total_sim:.0f} simulated s), one batch on "
          f"{numba.get_num_threads()} threads; tight reference {source}; best of 2")
    times = {}
    runs = (("rk4", "rk4", 0.0), ("rosw", "rosw", 0.0), (f"rosw ctrl {adaptive:g}", "rosw", adaptive),
            ("auto", "auto", 0.0))
    for label, name, tol in runs:
        c0 = time.process_time()
        times[label], grid = with_tolerance(tol, lambda: best_of(
            lambda: simulate(feathers, strokes, cycles=cycles, integrator=name), 2))
        grid_accuracy(label, grid, tight, strokes, feathers, times[label])
        print(f"  {'':28s} CPU {(time.process_time() - c0) / 2:6.2f} s per run (both threads; / "
              f"{numba.get_num_threads()} = {(time.process_time() - c0) / 2 / numba.get_num_threads():.2f} s on "
              f"idle cores)")
        if name == "auto":
            print(f"  auto took ROS34PW2 for {int((grid.integrator.values == 'rosw').sum())} of 384 designs; "
                  f"not yet periodic after 10 cycles: {int((~grid.periodic).sum())}")
    print("  ratio RK4 / ROS34PW2 " + ", ".join(f"{label} {times['rk4'] / t:.2f}x" for label, t in times.items()
                                                if label != "rk4")
          + f" (target: grid <= 5 s); {total_sim / times['auto']:.0f} simulated s per wall s with auto")
    print(f"  best: {float(grid.mean_thrust.max()) * 1e3:.3f} mN at "
          f"{grid.isel(design=int(np.argmax(grid.mean_thrust.values))).width.item() * 1e3:.0f} x "
          f"{grid.isel(design=int(np.argmax(grid.mean_thrust.values))).length.item() * 1e3:.0f} mm")


if __name__ == "__main__":
    main()
