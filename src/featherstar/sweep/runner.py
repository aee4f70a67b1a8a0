"""Run a sweep: simulate the designs the store lacks, chunk by chunk, storing each chunk at once.

Two passes over the (lazy) grid keep memory bounded by the grid's key set, not its results:
the first builds and keys every design once and asks the store which are missing; the second
rebuilds only the missing designs (by grid position, not hashed again) into chunks (grouped by
simulation options, since one ``simulate`` batch shares them), runs each chunk and stores its
rows in one transaction before the next. Results never accumulate in memory; the dataset is
built from the store afterwards with the keys the first pass found (``SweepRun.keys``).

Several sweeps can run as one stream (``specs``: a sequence of SweepSpec, e.g. one grid under
each posterior draw of a model file, ``featherstar.sweep.posterior``): positions run over the first
spec's grid, then the second's, and so on, and a chunk may hold designs of several specs, so the
batched kernel takes many (design, draw) pairs at once.

Executors: local (the batched kernel on all cores, the default) or a Dask distributed cluster
(``scheduler`` address; see ``featherstar.sweep.distributed``).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from typing import Any, Callable, Iterator, Sequence

from featherstar.feather import SimulationOptions
from featherstar.feather.plan import plan_design
from featherstar.sweep.config import SweepSpec
from featherstar.sweep.defaults import CHUNK_COST_PER_THREAD, DEFAULT_CHUNK_SIZE, MIN_CHUNK_DESIGNS_PER_THREAD
from featherstar.sweep.execute import Task, simulate_chunk
from featherstar.sweep.options import SweepOptions, design_objects
from featherstar.sweep.schema import row_key
from featherstar.sweep.store import ResultStore

log = logging.getLogger(__name__)

#: Chunks' worth of missing designs sorted by cost together (see ``_balanced``).
BALANCE_WINDOW = 16
#: Designs hashed per store query in the first pass.
SCAN_BATCH = 2048

#: progress(computed so far, to compute in all) after each stored chunk.
ProgressCallback = Callable[[int, int], None]
#: One sweep, or several run as one stream (positions in order: the first spec's grid, then the next's).
Specs = SweepSpec | Sequence[SweepSpec]


def as_specs(spec: Specs) -> tuple[SweepSpec, ...]:
    """``spec`` as a tuple of sweeps (ValueError when empty)."""
    specs = (spec,) if isinstance(spec, SweepSpec) else tuple(spec)
    if not specs:
        raise ValueError("no sweep to run: got an empty sequence of sweeps")
    return specs


def iter_points(spec: Specs) -> Iterator[tuple[dict[str, Any], SweepOptions]]:
    """(edge-unit values, the sweep's options) of every design, spec after spec, in grid order (lazy)."""
    for s in as_specs(spec):
        for values in s.grid.points(s.options):
            yield values, s.options


@dataclasses.dataclass(frozen=True)
class SweepRun:
    """What one run did.

    Attributes:
        designs: designs in the grid.
        computed: designs simulated in this run.
        stored: designs found in the store (not simulated again).
        diverged: designs of this run that diverged (stored as such).
        elapsed_s: wall time of the run [s].
        keys: (designs,) row key of every design, in grid order (for ``build_dataset``).
    """

    designs: int
    computed: int
    stored: int
    diverged: int
    elapsed_s: float
    keys: tuple[str, ...] = dataclasses.field(repr=False)


@dataclasses.dataclass(frozen=True)
class Scan:
    """What the first pass found.

    Attributes:
        keys: (designs,) row key of every design, in grid order.
        missing: key -> grid position (first, when a grid names one design twice) of every
            design the store lacks.
        points: grid points whose key is missing (more than ``len(missing)`` when a grid names
            one design twice, e.g. two names for one drag model).
    """

    keys: tuple[str, ...]
    missing: dict[str, int]
    points: int


def iter_tasks(spec: Specs) -> Iterator[tuple[Task, SimulationOptions]]:
    """Every design of the grid (or grids) as (task, its simulation options), in grid order (lazy)."""
    for values, options in iter_points(spec):
        feather, stroke, opts = design_objects(values, options)
        yield Task(row_key(feather, stroke, opts), values, feather, stroke), opts


def grid_keys(spec: Specs) -> Iterator[str]:
    """Store keys of every design, in grid order (lazy)."""
    for task, _ in iter_tasks(spec):
        yield task.key


def scan(spec: Specs, store: ResultStore) -> Scan:
    """The first pass: key every design once and ask the store, SCAN_BATCH keys a query."""
    keys: list[str] = []
    missing: dict[str, int] = {}
    points = 0

    def flush(start: int) -> None:
        nonlocal points
        batch = keys[start:]
        have = store.existing(batch)
        for i, k in enumerate(batch, start):
            if k not in have:
                points += 1
                missing.setdefault(k, i)

    start = 0
    for key in grid_keys(spec):
        keys.append(key)
        if len(keys) - start >= SCAN_BATCH:
            flush(start)
            start = len(keys)
    if len(keys) > start:
        flush(start)
    return Scan(tuple(keys), missing, points)


def missing_keys(spec: Specs, store: ResultStore) -> dict[str, int]:
    """Keys of the grid's designs that the store lacks, each with its grid position."""
    return scan(spec, store).missing


def _balanced(tasks: list[Task], options: SimulationOptions, chunk_size: int, chunk_cost: float,
              min_designs: int) -> list[list[Task]]:
    """``tasks`` sorted by cost (``DesignPlan.sweep_cost``) and cut into chunks of about equal
    cost (within a design of it), as few as keep each near ``chunk_cost`` and within ``chunk_size``
    designs, each of ``min_designs`` at least where there are enough (``chunk_size`` permitting; a
    short last chunk joins the one before). Designs of a chunk cost about the same, so the batched
    kernel's static split over cores keeps every core busy until the chunk ends, and no chunk runs
    long (a kill loses one chunk)."""
    plans = sorted(((plan_design(t.feather, t.stroke, options).sweep_cost, t) for t in tasks), key=lambda ct: ct[0])
    if not plans:
        return []
    floor = max(1, min(min_designs, chunk_size))
    total = sum(cost for cost, _ in plans)
    count = max(1, math.ceil(total / chunk_cost), math.ceil(len(plans) / chunk_size))
    share = total / max(1, min(count, len(plans) // floor))
    chunks: list[list[Task]] = [[]]
    done = 0.0  # cost of the designs placed so far
    for cost, task in plans:
        chunk = chunks[-1]
        # Close before this design at the chunk size, or (keeping min_designs) once the design's
        # midpoint passes the end of the open chunk's share of the total.
        past_share = done + 0.5 * cost > share * len(chunks)
        if chunk and (len(chunk) >= chunk_size or (past_share and len(chunk) >= floor)):
            chunks.append([])
        chunks[-1].append(task)
        done += cost
    if len(chunks) > 1 and len(chunks[-1]) < floor and len(chunks[-2]) + len(chunks[-1]) <= chunk_size:
        chunks[-2] += chunks.pop()
    return chunks


def iter_chunks(spec: Specs, missing: dict[str, int], chunk_size: int, window: int = BALANCE_WINDOW,
                chunk_cost: float | None = None,
                min_designs: int | None = None) -> Iterator[tuple[list[Task], SimulationOptions]]:
    """Chunks of at most ``chunk_size`` missing designs sharing their options, of about equal cost
    near ``chunk_cost`` and ``min_designs`` at least (``_balanced``; by default
    CHUNK_COST_PER_THREAD and MIN_CHUNK_DESIGNS_PER_THREAD times the kernel's threads) (second pass).

    ``missing``: key -> grid position (``missing_keys``); only those positions are built again,
    under the key the first pass found. Consumes ``missing``: each key is removed as its design
    is queued (a key the grid names twice runs once).

    Missing designs are gathered ``window`` chunks at a time and balanced (``_balanced``), so
    memory stays bounded by the window, not the grid.
    """
    import numba

    threads = numba.get_num_threads()
    cost = CHUNK_COST_PER_THREAD * threads if chunk_cost is None else chunk_cost
    least = MIN_CHUNK_DESIGNS_PER_THREAD * threads if min_designs is None else min_designs
    at = {i: key for key, i in missing.items()}
    pending: dict[SimulationOptions, list[Task]] = {}
    for i, (values, options) in enumerate(iter_points(spec)):
        key = at.pop(i, None)
        if key is None:
            continue
        del missing[key]
        feather, stroke, opts = design_objects(values, options)
        task = Task(key, values, feather, stroke)
        group = pending.setdefault(opts, [])
        group.append(task)
        if len(group) >= chunk_size * window:
            for chunk in _balanced(group, opts, chunk_size, cost, least):
                yield chunk, opts
            pending[opts] = []
    for opts, group in pending.items():
        for chunk in _balanced(group, opts, chunk_size, cost, least):
            yield chunk, opts


def run_sweep(spec: Specs, store: ResultStore, chunk_size: int = DEFAULT_CHUNK_SIZE,
              scheduler: str | None = None, progress: ProgressCallback | None = None,
              scheduler_timeout: float = 10.0) -> SweepRun:
    """Simulate every design of ``spec`` missing from ``store`` and store it.

    Args:
        spec: the grid and its options, or several sweeps run as one stream (``Specs``).
        store: where finished designs go (and are looked up).
        chunk_size: designs per ``simulate`` batch (>= 1).
        scheduler: a Dask scheduler address (``tcp://host:8786``), or None to run locally.
        progress: called as progress(computed, to_compute) after each stored chunk.
        scheduler_timeout: seconds to wait for the scheduler to answer [s].

    Returns:
        SweepRun with the counts (over every spec's designs; ``keys`` spec after spec).
        Interrupting (Ctrl-C) loses only the chunks in flight.
    """
    if chunk_size < 1:
        raise ValueError(f"chunk size must be >= 1, got {chunk_size!r}")
    t0 = time.perf_counter()
    specs = as_specs(spec)
    name = specs[0].name
    designs = sum(s.grid.size for s in specs)
    found = scan(specs, store)
    missing, missing_points = found.missing, found.points
    todo = len(missing)
    log.info("sweep %s: %d designs, %d stored, %d to compute", name, designs, designs - missing_points, todo)
    counts = {"computed": 0, "diverged": 0}

    def finish(rows: list[dict]) -> None:
        store.put_many(rows)
        counts["computed"] += len(rows)
        counts["diverged"] += sum(r["status"] != "ok" for r in rows)
        if progress:
            progress(counts["computed"], todo)

    if progress:
        progress(0, todo)
    if todo:
        chunks = iter_chunks(specs, missing, chunk_size)  # consumes the set as it goes
        if scheduler:
            from featherstar.sweep.distributed import run_distributed

            run_distributed(chunks, scheduler, finish, timeout=scheduler_timeout)
        else:
            for tasks, opts in chunks:
                finish(simulate_chunk(tasks, opts))
    run = SweepRun(designs=designs, computed=counts["computed"], stored=designs - missing_points,
                   diverged=counts["diverged"], elapsed_s=time.perf_counter() - t0, keys=found.keys)
    log.info("sweep %s: computed %d (%d diverged) in %.1f s", name, run.computed, run.diverged, run.elapsed_s)
    return run
