"""Simulated results for the findings (featherstar.calibrate.findings.table): the thrust of every
design the thrust findings name, in one batch of the feather simulator.

Controller 3 is ``featherstar.swim.experiments.controller3`` (the design study's weakest
controller for the 120 x 40 mm feather at the defaults, since the source gives no values),
fixed once so that every parameter set is judged on the same three strokes.

The rod-speed findings (``quantity = "rod_speed"``) are evaluated with the source's rod swim
(``swim.experiments``: the single ring sliding down the rod in the 1 m tank, servo on,
quasi-steady feather drag, the point's values in the feather simulator and in the feathers' drag
in the stream, as ``swim --model-file`` sets them), only for the designs those findings name
(2 geometries x 2 controllers). The speed is the steady one (``rod_speed``); the runs are
ROD_DURATION_S long (see there) and their speeds kept in the store's table ROD_TABLE, keyed by
the point, the design, the duration and MODEL_VERSION, so a rerun swims nothing.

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

from featherstar.calibrate.findings.table import Finding, Results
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
#: Rod runs [s]. Measured (1 m tank, servo on, defaults and the grid's corners E 0.8 / 3 GPa,
#: drag 0.7 / 1.4, added mass 0.5 / 1.5): the downward speed is within 1 % of its final value after
#: 4.0-12.1 s (slowest: E 0.8, drag 0.7, added mass 0.5, whose small drag lets the speed build up
#: longest); 18 s is 1.5x the slowest. A run that reaches the floor first (from 14 s at the fastest)
#: has settled by then. The source's runs went to the floor or 60 s; 60 s would cost 3x the swim.
ROD_DURATION_S = 18.0
#: The steady speed: the mean downward speed over the run's last ROD_TAIL_S [s]; a run counts as
#: settled when that differs by <= ROD_SETTLED of the same mean ROD_TAIL_S earlier.
ROD_TAIL_S = 1.0
ROD_SETTLED = 0.01
#: Which points get the rod-speed findings: ``all``; ``axes`` (quick: the defaults and the points
#: with one parameter off its default, each parameter's effect alone); ``none``.
ROD_MODES = ("all", "axes", "none")
#: The store's table of rod speeds (beside the sweep rows of ``designs``).
ROD_TABLE = "findings_rod_speed"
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
    grid, and how many designs were simulated and how many came from the store; for the rod-speed
    findings the mode (ROD_MODES), the points evaluated, the runs swum and reused, and the runs
    that had not settled (their point's values and design)."""

    points: list[Point]
    grid: dict[str, tuple[float, ...]]
    cycles: int
    simulated: int
    reused: int
    rod_mode: str = "none"
    rod_points: int = 0
    rod_swum: int = 0
    rod_reused: int = 0
    rod_unsettled: tuple = ()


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


def point_model(params: Mapping[str, float], model=None):
    """A Model with the point's feather values ``params`` (grid keys, edge units) over ``model``'s."""
    from featherstar.model.modelfile import model_from_dict

    pm = model_from_dict({"feather": dict(params)}, None) if params else None
    if model is None or pm is None:
        return pm if model is None else model
    return dataclasses.replace(model, feather={**model.feather, **pm.feather})


def rod_speed(width_mm: float, length_mm: float, stroke: Stroke, model=None,
              duration: float = ROD_DURATION_S) -> tuple[float, bool]:
    """(steady downward speed [m/s], settled) of the single ring with ``width_mm`` x ``length_mm``
    feathers and ``stroke`` on the rod (see the module docstring), with ``model`` (a Model or None)."""
    import numpy as np

    from featherstar.swim.experiments import ROD_TANK, model_options, model_robot, ring_configuration, with_feathers
    from featherstar.swim.simulate import SwimOptions, swim

    robot = with_feathers(model_robot(model), width_mm * 1e-3, length_mm * 1e-3, stroke)
    ds = swim(ring_configuration(robot), SwimOptions(duration=duration, mode="rod", tank=ROD_TANK, servo=True,
                                                     **model_options(model)))
    t, z = ds["time"].values, ds["position"].values[:, 2]

    def tail_speed(end: float) -> float:  # mean downward speed over [end - ROD_TAIL_S, end]
        z0, z1 = np.interp([end - ROD_TAIL_S, end], t, z)
        return float(z0 - z1) / ROD_TAIL_S

    v = tail_speed(float(t[-1]))
    before = tail_speed(float(t[-1]) - ROD_TAIL_S) if t[-1] >= 2 * ROD_TAIL_S else 0.0
    return v, bool(abs(v - before) <= ROD_SETTLED * abs(v))


def _rod_key(params: Mapping[str, float], design: tuple[float, float, int], stroke, model, duration: float) -> str:
    import hashlib
    import json

    from featherstar.feather import MODEL_VERSION

    doc = {"quantity": "rod_speed", "params": dict(params), "design": list(design),
           "stroke": [stroke.rise, stroke.fall, stroke.hold, stroke.amplitude, stroke.shape],
           "model": model.to_dict() if model is not None else None, "duration_s": duration, "tail_s": ROD_TAIL_S,
           "swim": "single ring, rod, 1 m tank, servo, quasi-steady", "model_version": MODEL_VERSION}
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()


class _RodTable:
    """Rod speeds in the store's file (table ROD_TABLE), or in memory without a store."""

    TIMEOUT_S = 60.0

    def __init__(self, path: str | Path | None):
        import sqlite3

        self.path = path
        self.db = None if path is None else sqlite3.connect(str(path), timeout=self.TIMEOUT_S, isolation_level=None)
        self._execute(f"CREATE TABLE IF NOT EXISTS {ROD_TABLE} (key TEXT PRIMARY KEY, params TEXT NOT NULL, "
                      "speed_m_s REAL NOT NULL, settled INTEGER NOT NULL, created REAL NOT NULL)", ())

    def _execute(self, query: str, args: tuple) -> list[tuple]:
        """Rows of ``query``; waits out another process's lock like the result store does."""
        from featherstar.sweep.store import retry_busy

        if self.db is None:
            return []
        db = self.db
        return retry_busy(lambda: db.execute(query, args).fetchall(), str(self.path), self.TIMEOUT_S,
                          "using its rod-speed table")

    def get(self, key: str) -> tuple[float, bool] | None:
        rows = self._execute(f"SELECT speed_m_s, settled FROM {ROD_TABLE} WHERE key = ?", (key,))
        return None if not rows else (float(rows[0][0]), bool(rows[0][1]))

    def put(self, key: str, params: dict, speed: float, settled: bool) -> None:
        import json
        import time

        self._execute(f"INSERT OR REPLACE INTO {ROD_TABLE} VALUES (?, ?, ?, ?, ?)",
                      (key, json.dumps(params, sort_keys=True), speed, int(settled), time.time()))

    def close(self) -> None:
        if self.db is not None:
            self.db.close()


def _rod_points(points: list[dict[str, float]], defaults: dict[str, float], mode: str) -> list[int]:
    """Indices of the points that get the rod-speed findings (ROD_MODES)."""
    from featherstar.errors import require_choice

    require_choice("rod findings mode", mode, ROD_MODES)
    if mode == "none":
        return []
    if mode == "all":
        return list(range(len(points)))
    return [i for i, p in enumerate(points) if sum(v != defaults[k] for k, v in p.items()) <= 1]


def rod_results(findings: list[Finding], points: list[dict[str, float]], which: list[int], model=None,
                store: str | Path | None = None, duration: float = ROD_DURATION_S,
                progress: Callable[[int, int], None] | None = None) -> tuple[dict[int, dict], int, int, list]:
    """Rod speeds of the designs the rod-speed findings need at points ``which`` (indices of
    ``points``): ({index: {(w_mm, l_mm, controller): speed [m/s]}}, swum, reused, unsettled runs)."""
    keys = sorted({k for f in findings if f.quantity == "rod_speed" for k in f.needs()})
    out: dict[int, dict] = {}
    swum = reused = 0
    unsettled: list = []
    if not keys or not which:
        return out, swum, reused, unsettled
    ctrl = controllers()
    table = _RodTable(store)
    try:
        for n, i in enumerate(which):
            mdl = point_model(points[i], model)
            speeds = {}
            for w, l, c in keys:
                key = _rod_key(points[i], (w, l, c), ctrl[c], model, duration)
                got = table.get(key)
                if got is None:
                    got = rod_speed(w, l, ctrl[c], mdl, duration)
                    table.put(key, {**points[i], "width_mm": w, "length_mm": l, "controller": c,
                                    "duration_s": duration}, *got)
                    swum += 1
                else:
                    reused += 1
                if not got[1]:
                    unsettled.append({**points[i], "design": [w, l, c]})
                speeds[(w, l, c)] = got[0]
            out[i] = speeds
            if progress:
                progress(n + 1, len(which))
    finally:
        table.close()
    if unsettled:
        log.warning("findings search: %d rod runs had not settled within %g s (their speed is the last %g s')",
                    len(unsettled), duration, ROD_TAIL_S)
    return out, swum, reused, unsettled


def search(findings: list[Finding], grid: Mapping[str, Sequence[float]] | None = None, cycles: int = 10,
           model=None, store: str | Path | None = None, progress: Callable[[int, int], None] | None = None,
           rod: str = "all") -> Search:
    """Every grid point's thrust results and findings, the designs simulated in batches of CHUNK.

    ``model`` (featherstar.model.Model or None) sets what the grid does not vary (it must not set
    a grid key: ``model.modelfile.check_against_grid``). With ``store`` (a sweep result store,
    ``featherstar.sweep.store.ResultStore``; rows keyed by ``sweep.schema.row_key`` as a sweep's,
    so a sweep's store serves too), stored designs are not simulated again and each finished
    chunk is stored at once: an interrupted search resumes, a rerun simulates nothing.
    ``progress(done, total)`` is called after each chunk (designs). ``rod`` (ROD_MODES): the
    points at which the rod-speed findings are evaluated (``rod_results``; in the same store).
    """
    import itertools

    from featherstar.feather import SimulationOptions
    from featherstar.sweep.store import ResultStore

    from featherstar.errors import require_choice

    require_choice("rod findings mode", rod, ROD_MODES)   # before any work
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
    which = _rod_points(points, defaults, rod)
    speeds, swum, rod_reused, unsettled = rod_results(findings, points, which, model, store)
    out = []
    for i, p in enumerate(points):
        chunk = tasks[i * len(keys):(i + 1) * len(keys)]
        table = {k: thrust[t.key] for k, t in zip(keys, chunk) if math.isfinite(thrust[t.key])}
        res: Results = {"thrust": table}
        if i in speeds:
            res["rod_speed"] = speeds[i]
        out.append(Point(p, res, {f.id: f.evaluate(res) for f in findings}))
    return Search(out, checked, cycles, len(todo), reused, rod, len(which), swum, rod_reused, tuple(unsettled))
