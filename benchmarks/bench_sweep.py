"""The whole paper grid from the command line: cold (empty store) and warm (all stored).

Runs ``featherstar sweep --grid paper --out DIR --json --quiet`` as a subprocess, twice in a
fresh folder (cold, then warm), at the default fidelity (10 cycles, 10 elements, water, flat-plate
drag, figures on). Prints wall time and peak resident memory of each run (os.wait4 rusage of that
child), the warm/cold ratio and, as the baseline in the same run, the raw kernel: the same 384
designs as one ``simulate`` batch in this process (so cold / baseline is the sweep's overhead:
chunking, hashing, storing, dataset, figures, interpreter start), and the same command run in this
process after a first run here, with figures and without (what it costs beyond the kernel without
the interpreter's start, the imports and numba's cache load). Targets: cold < 60 s, warm < 2 s
on a 2-core machine; issue 22: the cold run within 1.3x the baseline. Also the cold run's CPU
time in all its processes (the helper that writes the outputs and its figure workers included)
and the floor that sets on this machine's cores; and the least any fresh process with these
libraries can take (``print_floor``): its kernel cannot start before the interpreter's start, the
imports and numba's cache load (timed in a fresh process that does only that), and the CPU time
of that start, the kernel, the outputs' imports and the three figures shares the cores at best.
Then the split of a third,
cold run under cProfile (``--no-split`` skips it): the kernel, the per-design Python around it,
the work estimate, the store, the Dataset, the netCDF file, the figures (drawn in worker processes
while this one writes the netCDF file: what this process spends on them), the wait for the
helper process that writes them all where one is used (``featherstar.sidecar``: then the three
rows before it are empty, as the helper is not profiled) and the imports (the profiler inflates
the Python parts; the parts overlap where an import happens inside one).
Not a test: it prints figures and never fails on time.

    .venv/bin/python benchmarks/bench_sweep.py [--keep DIR] [--no-baseline] [--no-split]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

COLD_TARGET_S = 60.0
WARM_TARGET_S = 2.0


def run_cli(out: Path) -> dict:
    """Run the sweep command once; wall time [s], peak RSS [MiB] and its JSON."""
    cmd = [sys.executable, "-m", "featherstar", "sweep", "--grid", "paper", "--out", str(out), "--json", "--quiet"]
    with tempfile.TemporaryFile() as so, tempfile.TemporaryFile() as se:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=so, stderr=se)
        _, status, usage = os.wait4(proc.pid, 0)  # this child's own rusage, not all children's
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)  # + its waited-for helper and figure workers
        proc.returncode = os.waitstatus_to_exitcode(status)
        so.seek(0)
        se.seek(0)
        stdout, stderr = so.read(), se.read()
    if proc.returncode != 0:
        raise SystemExit(f"sweep failed ({proc.returncode}):\n{stderr.decode()}")
    peak = usage.ru_maxrss / 1024  # Linux reports KiB
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    return {"wall_s": wall, "peak_rss_mib": peak, "cpu_s": cpu, "result": json.loads(stdout)}


def baseline() -> tuple[float, float]:
    """Wall and CPU time [s] (all threads) of the 384 designs as one simulate batch in this process
    (warm JIT cache)."""
    from featherstar.sweep import paper_spec
    from featherstar.sweep.execute import simulate_chunk
    from featherstar.sweep.runner import iter_tasks

    spec = paper_spec()
    pairs = list(iter_tasks(spec))
    simulate_chunk([pairs[0][0]], pairs[0][1])  # load the compiled kernel from numba's cache
    t0, c0 = time.perf_counter(), time.process_time()
    simulate_chunk([t for t, _ in pairs], pairs[0][1])
    return time.perf_counter() - t0, time.process_time() - c0


#: A fresh process that does only what must come before a sweep's kernel can start: the
#: interpreter's start, the imports and numba's load of the cached kernel (one design simulated,
#: twice: the second call's time is printed and taken off, so that only the start remains).
PROBE_KERNEL = """
import time
from featherstar.sweep import paper_spec
from featherstar.sweep.execute import simulate_chunk
from featherstar.sweep.runner import iter_tasks
pairs = list(iter_tasks(paper_spec()))
simulate_chunk([pairs[0][0]], pairs[0][1])
t0 = time.perf_counter()
simulate_chunk([pairs[0][0]], pairs[0][1])
print(time.perf_counter() - t0)
"""
#: A fresh process that imports what the sweep's outputs need, as its helper does before the
#: kernel ends (``featherstar.sweep.summary.prepare_steps``: xarray, its netCDF writer,
#: matplotlib): the outputs' share of the start, without any figure or file. It prints the CPU
#: time of those steps alone: the helper is forked, so it pays no interpreter start of its own.
PROBE_OUTPUTS = """
import time
from featherstar.sweep.summary import prepare_steps
c0 = time.process_time()
for step in prepare_steps(figures=True):
    step()
print(time.process_time() - c0)
"""


def probe(code: str, repeats: int = 3) -> tuple[float, float, float]:
    """(wall [s], CPU [s], the seconds it prints on its last line) of a fresh ``python -c code``,
    the best of ``repeats`` by wall time."""
    best = (float("inf"), float("inf"), float("inf"))
    for _ in range(repeats):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        done = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
        best = min(best, (wall, cpu, float(done.stdout.split()[-1])))
    return best


def in_process(folder: Path) -> dict[str, float]:
    """Wall time [s] of the sweep command run in this process (``featherstar.cli.main``) after a
    first run here (imports done, kernels loaded): with figures and without (``--no-figures``),
    each into a fresh folder. What the command costs beyond its kernel, without the interpreter's
    start, the imports and numba's cache load (which a fresh process pays, see the cold run)."""
    import contextlib
    import io

    from featherstar.cli import main as cli_main

    def once(name: str, *extra: str) -> float:
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(io.StringIO()):
            rc = cli_main(["sweep", "--grid", "paper", "--out", str(folder / name), "--json", "--quiet", *extra])
        if rc != 0:
            raise SystemExit(f"in-process sweep failed ({rc})")
        return time.perf_counter() - t0

    once("first")
    return {"figures": once("figures"), "no figures": once("none", "--no-figures")}


def figures_cpu(folder: Path) -> float:
    """CPU time [s] of the sweep's three figures drawn one after another in this process (imports
    done, the first drawing untimed), from the Dataset of a sweep written in ``folder``."""
    import xarray as xr

    from featherstar.sweep.figures import all_figures

    ds = xr.load_dataset(folder / "sweep.nc")
    all_figures(ds, folder / "untimed")
    c0 = time.process_time()
    all_figures(ds, folder / "timed")
    return time.process_time() - c0


#: The split's parts: (label, how to sum them) over cProfile's (file, function) entries.
SPLIT = (
    ("kernel (compiled batches, lanes)", "tottime", lambda f, fn: (f.endswith("feather/kernel.py")
                                                                and fn.startswith("batch_"))
     or (f.endswith("feather/lanes.py") and fn.startswith("lanes_batch"))),
    ("simulate around the kernel", "cumtime", lambda f, fn: f.endswith("feather/simulate.py")
     and fn == "simulate_figures"),
    ("work estimate", "cumtime", lambda f, fn: f.endswith("sweep/cli.py") and fn == "check_sweep_work"),
    ("store writes", "cumtime", lambda f, fn: f.endswith("sweep/store.py") and fn == "put_many"),
    ("Dataset from the store", "cumtime", lambda f, fn: f.endswith("sweep/dataset.py") and fn == "build_dataset"),
    ("netCDF write", "cumtime", lambda f, fn: f.endswith("featherstar/netcdf.py") and fn == "write_netcdf"),
    ("figures (matplotlib's import, the fork, the wait for the workers)", "cumtime",
     lambda f, fn: f.endswith("sweep/figures.py") and fn in ("__init__", "result")),
    ("the wait for the helper's outputs (Dataset, netCDF, figures there)", "cumtime",
     lambda f, fn: f.endswith("featherstar/sidecar.py") and fn == "call"),
    ("imports (all, outermost)", "cumtime", lambda f, fn: f == "<frozen importlib._bootstrap>"
     and fn == "_find_and_load"),
)


def split(out: Path) -> tuple[float, list[tuple[str, float]]]:
    """(total [s], [(part, seconds)]) of one cold sweep under cProfile (``SPLIT``); 'simulate around
    the kernel' is simulate_figures less the kernel."""
    import pstats

    prof = out.parent / (out.name + ".prof")
    cmd = [sys.executable, "-m", "cProfile", "-o", str(prof), "-m", "featherstar", "sweep", "--grid", "paper",
           "--out", str(out), "--json", "--quiet"]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    total = time.perf_counter() - t0
    stats = pstats.Stats(str(prof)).stats  # type: ignore[attr-defined]
    parts = []
    for label, column, match in SPLIT:
        col = 2 if column == "tottime" else 3
        # cumtime of a recursive entry (nested imports) already counts only the outermost calls
        parts.append((label, sum(v[col] for (f, _, fn), v in stats.items() if match(f, fn))))
    parts[1] = (parts[1][0], parts[1][1] - parts[0][1])
    prof.unlink()
    return total, parts


def print_floor(base: float, base_cpu: float, start: tuple[float, float], outputs_cpu: float, figs_cpu: float,
                cores: int) -> None:
    """Print the least any fresh process with these libraries can take for the command, as a ratio
    to the baseline: its kernel cannot start before the interpreter, the imports and numba's
    load of the cached kernel (``PROBE_KERNEL``, a serial step), and all the CPU time of the least
    work (that start, the kernel, the outputs' imports ``PROBE_OUTPUTS`` and the figures) shares
    ``cores`` cores at best."""
    path = start[0] + base
    least_cpu = start[1] + base_cpu + outputs_cpu + figs_cpu
    print(f"a fresh process before its kernel can start (interpreter, imports, numba's cache load): {start[0]:.2f} s "
          f"wall, {start[1]:.2f} s CPU; then the kernel: {path:.2f} s, {path / base:.2f}x the baseline")
    print(f"least CPU time of the command: that start {start[1]:.2f} s + the kernel {base_cpu:.2f} s (all threads) "
          f"+ the outputs' imports {outputs_cpu:.2f} s + the three figures {figs_cpu:.2f} s "
          f"= {least_cpu:.2f} s, on {cores} cores at least {least_cpu / cores:.2f} s, {least_cpu / cores / base:.2f}x "
          f"the baseline")
    print(f"so with these libraries no fresh sweep of the paper grid can take less than "
          f"{max(path, least_cpu / cores) / base:.2f}x the baseline here")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--keep", metavar="DIR", help="run in DIR (emptied first) and keep it")
    parser.add_argument("--no-baseline", action="store_true",
                        help="skip the in-process kernel baseline and the in-process runs of the command")
    parser.add_argument("--no-split", action="store_true", help="skip the profiled run and its split")
    args = parser.parse_args()
    out = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="bench-sweep-"))
    shutil.rmtree(out, ignore_errors=True)
    try:
        cold = run_cli(out)
        warm = run_cli(out)
        shutil.rmtree(out)
        profiled = None if args.no_split else split(out)
    finally:
        if not args.keep:
            shutil.rmtree(out, ignore_errors=True)
    base, base_cpu = (None, None) if args.no_baseline else baseline()
    inproc = None
    if not args.no_baseline:
        with tempfile.TemporaryDirectory(prefix="bench-sweep-inproc-") as folder:
            inproc = in_process(Path(folder))
            figs_cpu = figures_cpu(Path(folder) / "figures")
        wall, cpu, second_call = probe(PROBE_KERNEL)
        start = (wall - second_call, cpu - second_call)
        outputs_cpu = probe(PROBE_OUTPUTS)[2]
    c, w = cold["result"], warm["result"]
    print(f"paper grid: {c['designs']} designs, {c['options']['cycles']} cycles, {c['options']['elements']} elements "
          f"({os.cpu_count()} cores)")
    print(f"cold: {cold['wall_s']:6.2f} s wall, peak RSS {cold['peak_rss_mib']:6.1f} MiB, computed {c['computed']} "
          f"(target < {COLD_TARGET_S:g} s: {'met' if cold['wall_s'] < COLD_TARGET_S else 'MISSED'})")
    print(f"warm: {warm['wall_s']:6.2f} s wall, peak RSS {warm['peak_rss_mib']:6.1f} MiB, computed {w['computed']} "
          f"(target < {WARM_TARGET_S:g} s: {'met' if warm['wall_s'] < WARM_TARGET_S else 'MISSED'})")
    print(f"warm / cold: {warm['wall_s'] / cold['wall_s']:.3f}")
    from featherstar.sidecar import usable_cores

    cores = usable_cores()
    print(f"cold run's CPU time, all its processes: {cold['cpu_s']:.2f} s; on {cores} cores it cannot take less than "
          f"{cold['cpu_s'] / cores:.2f} s (wall / that floor: {cold['wall_s'] / (cold['cpu_s'] / cores):.2f})")
    if base is not None:
        print(f"baseline, one batch of the 384 designs in-process: {base:6.2f} s ({base_cpu:.2f} s CPU); "
              f"cold sweep / baseline: "
              f"{cold['wall_s'] / base:.2f} (issue 22's target: 1.3)")
    if base is not None and base_cpu is not None and inproc is not None:
        print("the same command in this process, after a first run here (no start, imports or cache load): "
              + "; ".join(f"{k} {v:.2f} s, {v / base:.2f}x the baseline" for k, v in inproc.items()))
        print_floor(base, base_cpu, start, outputs_cpu, figs_cpu, cores)
    if profiled is not None:
        total, parts = profiled
        print(f"split of a cold run under cProfile ({total:.2f} s wall with the profiler):")
        for label, seconds in parts:
            print(f"  {label:66s} {seconds:6.2f} s  {seconds / total:6.1%}")
    b = c["best"]
    print(f"best: w {b['width_mm']:g} mm, l {b['length_mm']:g} mm, [{b['rise_s']:g}, {b['fall_s']:g}, "
          f"{b['hold_s']:g}] s: {b['mean_thrust_N'] * 1e3:.2f} mN")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
