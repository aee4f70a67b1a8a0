"""Speed of `calibrate feather --posterior` (issue 9: "a posterior of 2,000 samples under 15
minutes; say how many designs per second it sustained"; issue 22: under 3 minutes): E and drag
scale from 15 designs (the source's 5 experimental geometries x 3 controllers) at N = 10 elements
and 10 cycles, 8 walkers, 2000 kept samples, after the least-squares fit (timed apart). Baseline
in the same process: the designs of 16 likelihood evaluations (240) as one plain simulate batch
(every design for all its cycles), run before and after the posterior (the shared machine's load
drifts); the ratio is the posterior's designs per second over the baseline's. "Plain-batch
equivalent" is the posterior's time in units of the baseline's time per design, so that runs
under different loads compare. ``--plain``: no delayed acceptance and no settled cycles (every
proposal simulated for all its cycles: the sampler before issue 22).

    .venv/bin/python benchmarks/bench_posterior.py [--samples 2000] [--walkers 8] [--cycles 10] [--plain]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "calibrate"))

import numpy as np  # noqa: E402
from calibrate_helpers import CONTROLLERS, GEOMETRIES, TRUTH, simulator_csv_rows, write_csv  # noqa: E402

from featherstar.calibrate.readers import load_data  # noqa: E402
from featherstar.calibrate.fit import fit  # noqa: E402
from featherstar.calibrate.posterior.sampler import posterior  # noqa: E402
from featherstar.calibrate.predict import predict  # noqa: E402
from featherstar.feather import SimulationOptions  # noqa: E402

NAMES = ("modulus_gpa", "drag_scale")


def baseline(data, opts, count: int = 16) -> float:
    """Designs per second of one plain batch: ``count`` parameter sets x the data's designs."""
    thetas = np.column_stack([np.linspace(1.85, 1.95, count), np.linspace(1.25, 1.35, count)])
    t = time.perf_counter()
    predict(data, NAMES, thetas, options=opts)
    return count * len(data) / (time.perf_counter() - t)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=2000)
    ap.add_argument("--walkers", type=int, default=8)
    ap.add_argument("--cycles", type=int, default=10)
    ap.add_argument("--plain", action="store_true", help="no delayed acceptance, no settled cycles (before issue 22)")
    a = ap.parse_args()
    opts = SimulationOptions(cycles=a.cycles)
    rows = simulator_csv_rows(TRUTH, GEOMETRIES, CONTROLLERS, cycles=a.cycles)  # also compiles the kernel
    with tempfile.TemporaryDirectory() as tmp:
        data = load_data([write_csv(Path(tmp) / "d.csv", rows, std_N=4e-4, rng=np.random.default_rng(0))])
        baseline(data, opts, 4)  # compiles (or loads) what the first batch of each size needs (the lanes)
        before = baseline(data, opts)
        print(f"baseline before: {before:.1f} designs/s (240 designs, one batch); load {os.getloadavg()[0]:.1f}",
              flush=True)
        cache = Path(tmp) / "evaluations.jsonl"
        t = time.perf_counter()
        res = fit(data, NAMES, options=opts, cache=cache)
        t_fit = time.perf_counter() - t
        print(f"fit: {t_fit:.1f} s, {res.simulations} simulations; E {res.best[0]:.4f} +- {res.std[0]:.4f} GPa, "
              f"drag scale {res.best[1]:.4f} +- {res.std[1]:.4f}", flush=True)
        t = time.perf_counter()
        post = posterior(data, NAMES, res, options=opts, cache=cache, walkers=a.walkers, samples=a.samples, seed=0,
                         screen=not a.plain, settle=not a.plain,
                         progress=lambda m: print(f"  {time.perf_counter() - t:7.1f} s {m}", flush=True))
        t_post = time.perf_counter() - t
        after = baseline(data, opts)
    rate = post.simulations / t_post
    base = 0.5 * (before + after)
    print(f"baseline after: {after:.1f} designs/s; load {os.getloadavg()[0]:.1f}")
    print(f"posterior: {len(post.samples)} samples in {t_post:.1f} s ({t_post / 60:.1f} min), {post.walkers} walkers x "
          f"{post.steps} steps, {post.evaluations} evaluations, {post.simulations} simulations, {rate:.1f} designs/s; "
          f"ratio to the plain batch {rate / base:.2f}x (designs/s)")
    print(f"  plain-batch equivalent: the time of {t_post * base:.0f} designs of the baseline batch")
    print(f"  acceptance {post.acceptance:.3f}, tau {np.round(post.tau, 2).tolist()} steps, effective samples "
          f"{post.effective_samples:.0f}, {post.burn_rule}")
    if post.screen_from is not None:
        print(f"  delayed acceptance from step {post.screen_from}: {post.screened} proposals screened out "
              f"unsimulated, second-stage acceptance {post.screen_confirmed:.3f}")
    if post.settle is not None:
        print(f"  settled cycles per design {post.settle['cycles']}: {post.settle['short']} designs run short, "
              f"{post.settle['fallbacks']} rerun with every cycle")
    for n, m, s, q0, q1, j in zip(post.names, post.mean, post.std, post.q025, post.q975, res.std):
        print(f"  {n}: mean {m:.4f}, std {s:.4f} (Jacobian {j:.4f}), 95 % [{q0:.4f}, {q1:.4f}], truth {TRUTH[n]}")


if __name__ == "__main__":
    main()
