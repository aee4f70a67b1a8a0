"""Simulated results for the findings (featherstar.calibrate.findings): the thrust of every
design the thrust findings name, in one batch of the feather simulator.

Controller 3 is ``featherstar.swim.experiments.controller3`` (the design study's weakest
controller for the 120 x 40 mm feather at the defaults, since the source gives no values),
fixed once so that every parameter set is judged on the same three strokes.
"""

from __future__ import annotations

import functools

from featherstar.calibrate.findings import Finding, Results


@functools.lru_cache(maxsize=1)
def controllers() -> dict[int, object]:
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
#: 0.5-1.5, structural damping; a coarse grid, every point in one simulate batch.
GRID = {"modulus_gpa": (0.8, 1.3, 1.9, 3.0), "drag_scale": (0.7, 1.0, 1.4),
        "added_mass_coefficient": (0.5, 1.0, 1.5), "damping_time_s": (0.0, 0.002)}


def search(findings: list[Finding], grid: dict[str, tuple[float, ...]] | None = None, cycles: int = 10):
    """Every grid point's thrust results and findings: a list of ({parameter: value}, Results,
    {finding id: True/False/None}), in one batch of the feather simulator."""
    import itertools

    from featherstar.feather import FeatherParams, SimulationOptions, simulate
    from featherstar.model import schema

    grid = dict(GRID if grid is None else grid)
    keys = sorted({k for f in findings if f.quantity == "thrust" for k in f.needs()})
    ctrl = controllers()
    points = [dict(zip(grid, values)) for values in itertools.product(*grid.values())]
    feathers, strokes = [], []
    for p in points:
        changes = {schema.FEATHER_KEYS[k].field: v * schema.FEATHER_KEYS[k].to_si for k, v in p.items()}
        feathers += [FeatherParams.from_mm(w, l, **changes) for w, l, _ in keys]
        strokes += [ctrl[c] for _, _, c in keys]
    thrust = simulate(feathers, strokes, SimulationOptions(cycles=cycles)).mean_thrust.values
    out = []
    for i, p in enumerate(points):
        res = {"thrust": {k: float(t) for k, t in zip(keys, thrust[i * len(keys):(i + 1) * len(keys)])}}
        out.append((p, res, {f.id: f.evaluate(res) for f in findings}))
    return out
