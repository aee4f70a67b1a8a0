"""Speed of the feather simulator against the hand-written baseline, in one process.

Prints, for p* = [40 mm, 120 mm, 0.1 s, 0.5 s, 0 s] and 10 cycles, on one core: wall time per
design with RK4 and with ROS34PW2 (the linearly implicit Rosenbrock-W method) at N = 10, 20, 40
and their ratio, and at N = 10 against scipy.integrate.solve_ivp (LSODA) on a NumPy right-hand
side of the same equations; then the whole 384-design paper grid as one batch on all cores with
RK4, ROS34PW2 and auto (the default), each against a tight RK4 run (time step / 8), and their
ratio. Compilation is timed apart (first calls).

    .venv/bin/python benchmarks/bench_feather.py [--quick]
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


def per_design(feather, stroke, cycles, integrator, repeats=5):
    """(best wall time [s], Dataset) of one design on one core."""
    return best_of(lambda: simulate(feather, stroke, cycles=cycles, integrator=integrator), repeats)


def grid_accuracy(label, grid, ref, strokes, feathers, seconds):
    a, b = grid.mean_thrust.values, ref
    big = np.abs(b) > 0.05 * np.abs(b).max()
    rel_all = np.abs(a - b) / np.abs(b)
    rel = rel_all[big]
    worst = int(np.argmax(rel_all * big))
    print(f"  {label:28s} wall {seconds:6.2f} s, max {rel.max() * 100:.3f} % over the {big.sum()} designs above 5 % "
          f"of the best, median {np.median(rel) * 100:.4f} %; worst {strokes[worst].rise:.1f}/"
          f"{strokes[worst].fall:.1f}/"
          f"{strokes[worst].hold:.1f} s on {feathers[worst].width * 1e3:.0f} x {feathers[worst].length * 1e3:.0f} mm")
    return rel.max()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="3 cycles for the LSODA baseline and a dt/4 grid reference instead of dt/8")
    args = parser.parse_args()
    cycles = 10
    feather = FeatherParams(0.040, 0.120)
    stroke = Stroke.from_deg(0.1, 0.5, 0.0)
    simulated = cycles * stroke.period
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
    print("\np* = [40 mm, 120 mm, 0.1 s, 0.5 s, 0 s], 10 cycles (6 s simulated), one core")
    print(f"  {'N':>3s} {'RK4 ms':>8s} {'dt ms':>6s} {'ROS34PW2 ms':>12s} {'dt ms':>6s} {'ratio':>6s} "
          f"{'auto':>5s} {'RK4 mN':>9s} {'ROSW mN':>9s} {'diff %':>7s}")
    for n in (10, 20, 40):
        f = FeatherParams(0.040, 0.120, elements=n)
        ta, a = per_design(f, stroke, cycles, "rk4", repeats=1 if n == 40 else 3)
        tb, b = per_design(f, stroke, cycles, "rosw", repeats=3)
        print(f"  {n:3d} {ta * 1e3:8.1f} {float(a.time_step) * 1e3:6.3f} {tb * 1e3:12.1f} "
              f"{float(b.time_step) * 1e3:6.3f} "
              f"{ta / tb:6.2f} {str(simulate(f, stroke, cycles=1).integrator.values):>5s} "
              f"{float(a.mean_thrust) * 1e3:9.4f} {float(b.mean_thrust) * 1e3:9.4f} "
              f"{(float(b.mean_thrust) / float(a.mean_thrust) - 1) * 100:7.3f}")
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
    t0 = time.perf_counter()
    tight = simulate(feathers, strokes, cycles=cycles, dt_scale=scale, integrator="rk4", samples_per_cycle=4)
    t_tight = time.perf_counter() - t0
    print(f"\npaper grid: 384 designs x 10 cycles ({total_sim:.0f} simulated s), one batch on "
          f"{numba.get_num_threads()} threads; reference RK4 at dt x {scale} ({t_tight:.0f} s)")
    times = {}
    for name in ("rk4", "rosw", "auto"):
        t0 = time.perf_counter()
        grid = simulate(feathers, strokes, cycles=cycles, integrator=name)
        times[name] = time.perf_counter() - t0
        grid_accuracy(name, grid, tight.mean_thrust.values, strokes, feathers, times[name])
        if name == "auto":
            print(f"  auto took ROS34PW2 for {int((grid.integrator.values == 'rosw').sum())} of 384 designs; "
                  f"not yet periodic after 10 cycles: {int((~grid.periodic).sum())}")
    print(f"  ratio RK4 / ROS34PW2 {times['rk4'] / times['rosw']:.2f}x, RK4 / auto {times['rk4'] / times['auto']:.2f}x "
          f"(target: grid <= 5 s); {total_sim / times['auto']:.0f} simulated s per wall s with auto")
    print(f"  best: {float(grid.mean_thrust.max()) * 1e3:.3f} mN at "
          f"{grid.isel(design=int(np.argmax(grid.mean_thrust.values))).width.item() * 1e3:.0f} x "
          f"{grid.isel(design=int(np.argmax(grid.mean_thrust.values))).length.item() * 1e3:.0f} mm")


if __name__ == "__main__":
    main()
