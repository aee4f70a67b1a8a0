"""Simulated results for the findings (featherstar.calibrate.findings): the thrust of every
design the thrust findings name, in one batch of the feather simulator.

Controller 3 is ``featherstar.swim.experiments.controller3`` (the design study's weakest
controller for the 120 x 40 mm feather at the defaults, since the source gives no values),
fixed once so that every parameter set is judged on the same three strokes.

The search's designs are simulated and stored as a sweep's (``featherstar.sweep.execute``'s
chunks, ``featherstar.sweep.store.ResultStore`` rows under ``sweep.schema.row_key``): a rerun on
the same store simulates nothing, an interrupted one resumes, and a sweep's store serves it.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Mapping, Sequence

from featherstar.calibrate.findings import Finding, Results
from featherstar.sweep.execute import Task, simulate_chunk

if TYPE_CHECKING:
    from featherstar.stroke import Stroke

log = logging.getLogger(__name__)


@functools.lru_cache(maxsize=1)
def controllers() -> dict[int, Stroke]:
    """{1, 2, 3: Stroke}: p*'s, the second, and the poor one (see the module docstring)."""
    from featherstar.stroke import Stroke
    from featherstar.swim.experiments import controller3

    return {1: Stroke(0.1, 0.5, 0.0), 2: Stroke(0.1, 1.0, 1.0), 3: Stroke.from_deg(*controller3(False))}


def thrust_results(findings: list[Finding], model=None, cycles: int = 10) -> Results:
    """``{"thrust": {(width_mm, length_mm, controller): last-cycle mean thrust [N]}}`` of every
    design the thrust findings need, with ``model`` (featherstar.model.Model or None: defaults),
    after ``cycles`` stroke periods, in one simulate batch."""
    from featherstar.feather import FeatherParams, SimulationOptions, simulate

    keys = sorted({k for f in findings if f.quantity == "thrust" for k in f.needs()})
    ctrl = controllers()
    feathers = [FeatherParams.from_mm(w, l) for w, l, _ in keys]
    opts = SimulationOptions(cycles=cycles)
    if model is not None:
        feathers, opts = [model.apply_feather(f) for f in feathers], model.apply_options(opts)
    ds = simulate(feathers, [ctrl[c] for _, _, c in keys], opts)
    return {"thrust": {k: float(t) for k, t in zip(keys, ds.mean_thrust.values)}}


#: The plausible ranges searched (issue 9): E 0.8-3 GPa, drag scale, added-mass coefficient
#: 0.5-1.5, structural damping; a coarse grid (72 points).
GRID = {"modulus_gpa": (0.8, 1.3, 1.9, 3.0), "drag_scale": (0.7, 1.0, 1.4),
        "added_mass_coefficient": (0.5, 1.0, 1.5), "damping_time_s": (0.0, 0.002)}
#: ``--quick``: E and the drag scale only (12 points), the multipliers and damping at their defaults.
QUICK_GRID = {"modulus_gpa": (0.8, 1.3, 1.9, 3.0), "drag_scale": (0.7, 1.0, 1.4),
              "added_mass_coefficient": (1.0,), "damping_time_s": (0.0,)}
#: The model's defaults in the grid's keys (FeatherParams' defaults); always evaluated, so that
#: "holds with the defaults" is answered even on a grid without them.
DEFAULTS = {"modulus_gpa": 1.3, "drag_scale": 1.0, "added_mass_coefficient": 1.0, "damping_time_s": 0.0}
#: Designs per simulate batch: large enough to keep both cores busy, small enough that Ctrl-C
#: loses little (each finished chunk is in the store).
CHUNK = 120


@dataclasses.dataclass(frozen=True)
class Point:
    """One parameter set of the search: ``params`` {grid key: value (edge units)}, the thrust
    ``results`` (findings.Results; diverged designs left out) and ``holds`` {finding id: True,
    False or None (not evaluated)}."""

    params: dict[str, float]
    results: Results
    holds: dict[str, bool | None]


@dataclasses.dataclass(frozen=True)
class Search:
    """The search's points (the grid's, in order, then the defaults if the grid lacks them), the
    grid, and how many designs were simulated and how many came from the store."""

    points: list[Point]
    grid: dict[str, tuple[float, ...]]
    cycles: int
    simulated: int
    reused: int


def check_grid(grid: Mapping[str, Sequence[float]]) -> dict[str, tuple[float, ...]]:
    """The grid with each key a model-file feather key and each value within its plausible range
    (ValueError naming the key and the value)."""
    from featherstar.model import schema

    out = {}
    for name, values in grid.items():
        if name not in schema.FEATHER_KEYS:
            raise ValueError(f"findings grid: unknown parameter {name!r}; expected one of "
                             f"{', '.join(schema.FEATHER_KEYS)}")
        key = schema.FEATHER_KEYS[name]
        vals = tuple(float(v) for v in values)
        if not vals:
            raise ValueError(f"findings grid: {name} has no values")
        for v in vals:
            if not (math.isfinite(v) and key.low <= v <= key.high):
                raise ValueError(f"findings grid: {name} = {v!r} is outside [{key.low:g}, {key.high:g}]")
        out[name] = vals
    return out


def _tasks(points: list[dict[str, float]], keys: list[tuple[float, float, int]], model, options) -> list[Task]:
    from featherstar.feather import FeatherParams
    from featherstar.model import schema
    from featherstar.sweep.schema import row_key

    ctrl = controllers()
    tasks = []
    for p in points:
        changes: dict[str, Any] = {schema.FEATHER_KEYS[k].field: v * schema.FEATHER_KEYS[k].to_si for k, v in p.items()}
        for w, l, c in keys:
            feather = FeatherParams.from_mm(w, l)
            if model is not None:
                feather = model.apply_feather(feather)
            feather = dataclasses.replace(feather, **changes)
            stroke = ctrl[c]
            params = {"width_mm": w, "length_mm": l, "controller": c, **p}
            tasks.append(Task(row_key(feather, stroke, options), params, feather, stroke))
    return tasks


def search(findings: list[Finding], grid: Mapping[str, Sequence[float]] | None = None, cycles: int = 10,
           model=None, store: str | Path | None = None, progress: Callable[[int, int], None] | None = None) -> Search:
    """Every grid point's thrust results and findings, the designs simulated in batches of CHUNK.

    ``model`` (featherstar.model.Model or None) sets what the grid does not vary (it must not set
    a grid key: ``model.modelfile.check_against_grid``). With ``store`` (a sweep result store,
    ``featherstar.sweep.store.ResultStore``; rows keyed by ``sweep.schema.row_key`` as a sweep's,
    so a sweep's store serves too), stored designs are not simulated again and each finished
    chunk is stored at once: an interrupted search resumes, a rerun simulates nothing.
    ``progress(done, total)`` is called after each chunk (designs).
    """
    import itertools

    from featherstar.feather import SimulationOptions
    from featherstar.sweep.store import ResultStore

    checked = check_grid(GRID if grid is None else grid)
    if model is not None:
        from featherstar.model.modelfile import check_against_grid

        check_against_grid(model, list(checked))
    points = [dict(zip(checked, values)) for values in itertools.product(*checked.values())]
    defaults = {k: DEFAULTS.get(k, v[0]) for k, v in checked.items()}
    if defaults not in points:
        points.append(defaults)
    keys = sorted({k for f in findings if f.quantity == "thrust" for k in f.needs()})
    options = SimulationOptions(cycles=cycles)
    if model is not None:
        options = model.apply_options(options)
    tasks = _tasks(points, keys, model, options)
    thrust: dict[str, float] = {}
    db = ResultStore(store) if store is not None else None
    try:
        unique = list({t.key: t for t in tasks}.values())
        if db is not None:
            for key, row in db.get_many([t.key for t in unique]).items():
                thrust[key] = float(row["mean_thrust"])
        todo = [t for t in unique if t.key not in thrust]
        reused = len(unique) - len(todo)
        log.info("findings search: %d points x %d designs, %d stored, %d to simulate",
                 len(points), len(keys), reused, len(todo))
        for start in range(0, len(todo), CHUNK):
            rows = simulate_chunk(todo[start:start + CHUNK], options)
            if db is not None:
                db.put_many(rows)
            thrust.update((r["key"], float(r["mean_thrust"])) for r in rows)
            if progress:
                progress(min(start + CHUNK, len(todo)), len(todo))
    finally:
        if db is not None:
            db.close()
    out = []
    for i, p in enumerate(points):
        chunk = tasks[i * len(keys):(i + 1) * len(keys)]
        table = {k: thrust[t.key] for k, t in zip(keys, chunk) if math.isfinite(thrust[t.key])}
        res: Results = {"thrust": table}
        out.append(Point(p, res, {f.id: f.evaluate(res) for f in findings}))
    return Search(out, checked, cycles, len(todo), reused)
