"""Cost of design under uncertainty (`featherstar sweep --model-file F` with a [posterior]).

A grid under K posterior draws of the modulus runs as one stream of (design, draw) pairs
(``featherstar.sweep.posterior.run_posterior_sweep``: chunks of 32 pairs mixing draws). Baseline
in the same process: the same K grids run one after the other as K plain sweeps (``run_sweep``
with each draw's model file), each into a fresh store, so both compute every pair. The two are
timed alternately, best of ``--repeats`` (the shared machine's load drifts), and the ratio is
stream / baseline. Also printed: pairs per second and the overhead of building the posterior
Dataset (summaries over the draws) from the store. Not a test: it prints figures, never fails.

    .venv/bin/python benchmarks/bench_sweep_uncertainty.py [--draws 4] [--cycles 3] [--repeats 2]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--draws", type=int, default=4, help="posterior draws (modulus 1.2-1.5 GPa, evenly)")
    ap.add_argument("--cycles", type=int, default=3, help="stroke periods per design")
    ap.add_argument("--repeats", type=int, default=2, help="alternating repeats of stream and baseline")
    args = ap.parse_args()

    import numpy as np

    from featherstar.model.modelfile import model_from_dict
    from featherstar.report.sweep import quick_spec
    from featherstar.sweep import ResultStore, SweepOptions, SweepSpec, run_sweep
    from featherstar.sweep.posterior import build_posterior_dataset, draw_model, run_posterior_sweep
    from featherstar.warmup import warm_feather

    warm_feather()  # compile (or load) the kernels outside the timings
    moduli = np.linspace(1.2, 1.5, args.draws).round(4)
    model = model_from_dict({"posterior": {"names": ["modulus_gpa"], "samples": [[float(e)] for e in moduli]}})
    grid = quick_spec().grid  # 48 designs: w 25/40/50, l 80/120, rise, fall, hold 2 each
    spec = SweepSpec(grid, SweepOptions(cycles=args.cycles, model=model), name="bench-uncertainty")
    pairs = grid.size * args.draws

    def stream(folder: Path) -> float:
        with ResultStore(folder / "stream.sqlite") as store:
            t0 = time.perf_counter()
            prun = run_posterior_sweep(spec, store, draws=args.draws)
            t1 = time.perf_counter()
            build_posterior_dataset(prun, store)
            timings["dataset"] = min(timings.get("dataset", 1e9), time.perf_counter() - t1)
            assert prun.run.computed == pairs
            return t1 - t0

    def baseline(folder: Path) -> float:
        t0 = time.perf_counter()
        for row in range(args.draws):
            one = SweepSpec(grid, SweepOptions(cycles=args.cycles, model=draw_model(model, row)), name="bench")
            with ResultStore(folder / f"plain-{row}.sqlite") as store:
                assert run_sweep(one, store).computed == grid.size
        return time.perf_counter() - t0

    timings: dict[str, float] = {}
    best = {"stream": float("inf"), "baseline": float("inf")}
    for _ in range(args.repeats):
        for name, fn in (("baseline", baseline), ("stream", stream)):
            with tempfile.TemporaryDirectory() as tmp:
                best[name] = min(best[name], fn(Path(tmp)))
    print(f"grid {grid.size} designs x {args.draws} draws = {pairs} pairs, {args.cycles} cycles, "
          f"10 elements; best of {args.repeats}, load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"stream (one posterior sweep):     {best['stream']:7.2f} s  ({pairs / best['stream']:.1f} pairs/s)")
    print(f"baseline ({args.draws} plain sweeps):      {best['baseline']:7.2f} s  "
          f"({pairs / best['baseline']:.1f} pairs/s)")
    print(f"ratio stream / baseline:          {best['stream'] / best['baseline']:7.2f}")
    print(f"posterior Dataset from the store: {timings['dataset']:7.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
