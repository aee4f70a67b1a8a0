"""Sweep throughput at scale: 10^3 and 10^4 designs on a Dask LocalCluster of 2 workers and locally.

A finer 5-parameter grid (width, length, rise, fall, hold; ``scale_grid``) is swept into a fresh
SQLite store twice per size: locally in this process (the batched kernel on all cores: the
baseline) and through ``run_sweep(..., scheduler=...)`` on a ``distributed.LocalCluster`` of 2
worker processes with one thread each (the ``featherstar sweep --scheduler`` path). Each run is
followed by the dataset build from the store (``build_dataset``) and its netCDF file
(``save_dataset``). Printed per run: designs per second, the driver's (this process's) CPU time
per design, and the driver's peak resident memory (Linux VmHWM, reset before each run through
/proc/self/clear_refs: the whole process, so the in-process scheduler counts too; the worker
processes do not), beside the memory when the run began. Then: the ratio distributed/local
(issue 14's target: within 20 %), the peak's growth per design from the small to the large grid
(streaming: it must not grow with the number of designs), and what a 10^6-design study would
need at the full fidelity (10 cycles, 10 elements), whose cost per design against this run's is
measured here on a sample of the grid.

Designs are cheapened to keep the run to a few minutes (default 2 cycles, 4 elements; say so when
quoting). Not a test: it prints figures and never fails on time.

    .venv/bin/python benchmarks/bench_sweep_scale.py            # 10^3 and 10^4 designs
    .venv/bin/python benchmarks/bench_sweep_scale.py --quick    # 10^2 and 10^3 designs
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import math
import os
import re
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from featherstar.sweep import Axis, Grid, ResultStore, SweepOptions, SweepSpec, build_dataset, run_sweep, save_dataset

#: Values per axis (width, length, rise, fall, hold) of each grid size.
SHAPES = {
    100: (5, 5, 2, 2, 1),
    1000: (10, 5, 5, 2, 2),
    10000: (10, 10, 5, 5, 4),
}
#: Each axis's span (edge units): the paper grid's ranges.
SPANS = {"width_mm": (15.0, 50.0), "length_mm": (80.0, 140.0), "rise_s": (0.1, 0.5), "fall_s": (0.5, 1.0),
         "hold_s": (0.0, 1.0)}
#: The paper's fidelity, for the 10^6 extrapolation.
FULL_CYCLES, FULL_ELEMENTS = 10, 10
#: Designs of the small grid simulated at both fidelities for the cost ratio.
COST_SAMPLE = 64
TARGET_RATIO = 0.8


def scale_grid(designs: int) -> Grid:
    """The 5-parameter grid of ``designs`` designs (a key of SHAPES), evenly spaced over SPANS."""
    if designs not in SHAPES:
        raise ValueError(f"grid size must be one of {sorted(SHAPES)}, got {designs}")
    axes = []
    for (name, (low, high)), n in zip(SPANS.items(), SHAPES[designs]):
        values = np.linspace(low, high, n) if n > 1 else np.array([low])
        axes.append(Axis(name, tuple(round(float(v), 6) for v in values)))
    return Grid(axes=tuple(axes))


def _status_kib(field: str) -> int:
    """A /proc/self/status field [KiB] (VmRSS, VmHWM)."""
    with open("/proc/self/status") as f:
        match = re.search(rf"^{field}:\s+(\d+) kB", f.read(), re.M)
    if match is None:
        raise OSError(f"/proc/self/status has no {field}")
    return int(match.group(1))


def _reset_peak() -> None:
    """Reset VmHWM to the current RSS (Linux >= 4.0)."""
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")


@dataclasses.dataclass
class Phase:
    """One timed run: wall [s], this process's CPU [s] (and its Dask workers', summed), RSS at its
    start and its peak [MiB]."""

    label: str
    designs: int
    wall_s: float
    cpu_s: float
    rss_start_mib: float
    peak_mib: float
    result: Any = None
    worker_cpu_s: float | None = None

    @property
    def rate(self) -> float:
        return self.designs / self.wall_s

    @property
    def rise_mib(self) -> float:
        """How far the peak rose above the RSS at the run's start [MiB]."""
        return self.peak_mib - self.rss_start_mib

    def line(self) -> str:
        workers = "" if self.worker_cpu_s is None else f", workers {self.worker_cpu_s / self.designs * 1e3:6.2f}"
        return (f"  {self.label:24s} {self.wall_s:7.2f} s {self.rate:7.1f} designs/s; CPU ms/design: driver "
                f"{self.cpu_s / self.designs * 1e3:6.2f}{workers}; peak RSS {self.peak_mib:6.1f} MiB "
                f"(+{self.rise_mib:5.1f} over its start)")


def _cpu_s() -> float:
    """CPU time [s] this process has used (user + system, all its threads)."""
    t = os.times()
    return t.user + t.system


def timed(label: str, designs: int, fn: Callable[[], Any], client: Any = None) -> Phase:
    """Run ``fn`` as one Phase; with a Dask ``client``, its workers' CPU time is summed too."""
    w0 = sum(client.run(_cpu_s).values()) if client is not None else 0.0
    _reset_peak()
    rss0 = _status_kib("VmRSS") / 1024
    c0, t0 = _cpu_s(), time.perf_counter()
    out = fn()
    wall, c1 = time.perf_counter() - t0, _cpu_s()
    peak = _status_kib("VmHWM") / 1024
    phase = Phase(label, designs, wall, c1 - c0, rss0, peak, out)
    if client is not None:
        phase.worker_cpu_s = sum(client.run(_cpu_s).values()) - w0
    print(phase.line(), flush=True)
    return phase


def sweep_and_dataset(spec: SweepSpec, folder: Path, scheduler: str | None, chunk_size: int) -> dict:
    """Sweep ``spec`` into a fresh store in ``folder``, build its dataset and write it; sizes."""
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    with ResultStore(folder / "store.sqlite") as store:
        run = run_sweep(spec, store, chunk_size=chunk_size, scheduler=scheduler)
        if run.computed != spec.grid.size:
            raise RuntimeError(f"{run.computed} of {spec.grid.size} designs computed")
        ds = build_dataset(spec, store, run.keys)
        save_dataset(ds, folder / "sweep.nc", history="benchmarks/bench_sweep_scale.py")
        best = float(ds.mean_thrust.max())
    return {"best_N": best, "store_bytes": (folder / "store.sqlite").stat().st_size,
            "nc_bytes": (folder / "sweep.nc").stat().st_size}


def cost_ratio(options: SweepOptions) -> tuple[float, float]:
    """(seconds per design at the full fidelity / at ``options``, full-fidelity designs/s locally),
    both on COST_SAMPLE designs of the small grid simulated in this process."""
    from featherstar.sweep.execute import simulate_chunk
    from featherstar.sweep.runner import iter_tasks

    grid = scale_grid(1000)
    step = grid.size // COST_SAMPLE
    times = []
    for opts in (options, dataclasses.replace(options, cycles=FULL_CYCLES, elements=FULL_ELEMENTS)):
        pairs = list(iter_tasks(SweepSpec(grid, opts)))[::step][:COST_SAMPLE]
        simulate_chunk([pairs[0][0]], pairs[0][1])  # load (or compile) its kernel outside the timing
        t0 = time.perf_counter()
        for i in range(0, len(pairs), 32):
            simulate_chunk([t for t, _ in pairs[i:i + 32]], pairs[0][1])
        times.append(time.perf_counter() - t0)
    return times[1] / times[0], COST_SAMPLE / times[1]


def _warm_worker(cycles: int, elements: int) -> float:
    """On a worker: load the compiled kernels (one design); seconds it took."""
    t0 = time.perf_counter()
    from featherstar.sweep.distributed import simulate_on_worker
    from featherstar.sweep.runner import iter_tasks

    spec = SweepSpec(scale_grid(100), SweepOptions(cycles=cycles, elements=elements))
    task, opts = next(iter_tasks(spec))
    simulate_on_worker([task], opts)
    return time.perf_counter() - t0


def _compare(spec: SweepSpec, work: Path, scheduler: str, client: Any,
             chunk_size: int, workers: int) -> tuple[Phase, Phase]:
    """The local run and the Dask run of ``spec`` (their best thrust checked equal)."""
    n = spec.grid.size
    local = timed(f"{n:>6d} designs, local", n, lambda: sweep_and_dataset(spec, work / f"local{n}", None, chunk_size))
    dist = timed(f"{n:>6d} designs, dask x{workers}", n,
                 lambda: sweep_and_dataset(spec, work / f"dask{n}", scheduler, chunk_size), client)
    if not math.isclose(local.result["best_N"], dist.result["best_N"], rel_tol=1e-12):
        raise RuntimeError(f"best thrust differs: local {local.result['best_N']}, dask {dist.result['best_N']}")
    return local, dist


def report(results: dict[int, tuple[Phase, Phase]], ratio: float, full_rate: float) -> None:
    """Print the ratios, the memory growth and the 10^6-design extrapolation."""
    print(f"\nthroughput, dask / local (target >= {TARGET_RATIO:.0%}):")
    for n, (local, dist) in results.items():
        r = dist.rate / local.rate
        print(f"  {n:>6d} designs: {dist.rate:7.1f} / {local.rate:7.1f} designs/s = {r:5.2f} "
              f"({'met' if r >= TARGET_RATIO else 'MISSED'})")
    small, big = sorted(results)
    print("driver's peak RSS over the run's start, small -> large grid (streaming: no growth per design):")
    growth = {}
    for k, label in ((0, "local"), (1, "dask")):
        a, b = results[small][k], results[big][k]
        growth[label] = (b.rise_mib - a.rise_mib) * 2**20 / (big - small)
        print(f"  {label:5s}: +{a.rise_mib:5.1f} -> +{b.rise_mib:5.1f} MiB ({growth[label]:6.0f} B per extra design; "
              f"absolute peak {a.peak_mib:6.1f} -> {b.peak_mib:6.1f} MiB)")
    dist = results[big][1]
    store_b, nc_b = dist.result["store_bytes"] / big, dist.result["nc_bytes"] / big
    print(f"files: store {store_b:.0f} B/design, dataset {nc_b:.0f} B/design")

    # A 10^6-design study at the full fidelity, from the large grid's Dask run. CPU times, not wall
    # times: on a dedicated core a worker's CPU time per design is its wall time per design.
    worker_s = (dist.worker_cpu_s or 0.0) / big * ratio   # one worker thread's seconds per full design
    driver_s = dist.cpu_s / big                          # driver CPU per design: independent of fidelity
    print(f"\n10^6 designs at {FULL_CYCLES} cycles, {FULL_ELEMENTS} elements (each x{ratio:.1f} this run's cost, "
          f"measured on {COST_SAMPLE} designs; {full_rate:.1f} designs/s locally on {os.cpu_count()} cores here):")
    print(f"  one worker thread {worker_s * 1e3:.0f} ms CPU/design; the driver (client + scheduler) "
          f"{driver_s * 1e3:.2f} ms CPU/design, so one driver feeds at most {1 / driver_s:.0f} designs/s")
    for workers in (2, 16, 64, 256, 1024):
        rate = min(workers / worker_s, 1 / driver_s)
        bound = "  (driver-bound)" if workers / worker_s > 1 / driver_s else ""
        print(f"  {workers:5d} worker threads: {rate:8.1f} designs/s, {1e6 / rate / 3600:7.2f} h{bound}")
    extra = max(growth.values()) * (1e6 - big) / 2**20
    print(f"  files: store {store_b * 1e6 / 2**30:.2f} GiB, dataset {nc_b * 1e6 / 2**30:.2f} GiB; driver memory "
          f"{'+' if extra >= 0 else ''}{extra:.0f} MiB over the {big}-design peak (the larger growth above)")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="10^2 and 10^3 designs instead of 10^3 and 10^4")
    parser.add_argument("--cycles", type=int, default=2, help="stroke periods per design (default 2)")
    parser.add_argument("--elements", type=int, default=4, help="chain elements per feather (default 4)")
    parser.add_argument("--chunk-size", type=int, default=32, help="designs per chunk (default 32, the CLI's)")
    parser.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes (default 2)")
    parser.add_argument("--keep", metavar="DIR", help="work in DIR (emptied) and keep its stores and datasets")
    args = parser.parse_args()
    if args.cycles < 1 or args.elements < 2 or args.chunk_size < 1 or args.workers < 1:
        raise SystemExit(f"bad settings: cycles {args.cycles} (>= 1), elements {args.elements} (>= 2), "
                         f"chunk size {args.chunk_size} (>= 1), workers {args.workers} (>= 1)")
    from distributed import Client, LocalCluster

    sizes = (100, 1000) if args.quick else (1000, 10000)
    options = SweepOptions(cycles=args.cycles, elements=args.elements)
    work = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="bench-sweep-scale-"))
    shutil.rmtree(work, ignore_errors=True)
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}; {args.cycles} cycles, "
          f"{args.elements} elements, chunks of {args.chunk_size}; memory: this process's peak RSS (VmHWM)")
    try:
        # The local kernel loaded before any timing (its compile or cache load is not throughput).
        timed("local warm-up", 100,
              lambda: sweep_and_dataset(SweepSpec(scale_grid(100), options), work / "warm", None, args.chunk_size))
        t0 = time.perf_counter()
        with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                          dashboard_address=None, silence_logs=logging.ERROR) as cluster:
            with Client(cluster) as client:  # warms the workers and reads their CPU times; sweeps have their own
                warm = client.run(_warm_worker, args.cycles, args.elements)
                print(f"  cluster of {args.workers} workers up and warm in {time.perf_counter() - t0:.1f} s "
                      f"(kernel load per worker {', '.join(f'{v:.1f}' for v in warm.values())} s; not counted)")
                results = {n: _compare(SweepSpec(scale_grid(n), options), work, cluster.scheduler_address, client,
                                       args.chunk_size, args.workers) for n in sizes}
        ratio, full_rate = cost_ratio(options)
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)
    report(results, ratio, full_rate)
    return 0


if __name__ == "__main__":
    sys.exit(main())
