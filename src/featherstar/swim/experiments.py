"""The source's swimming experiments, as functions returning their runs and numbers.

- :func:`rod_experiment`: optimised 120 x 40 mm feathers against the 192 x 25 mm baseline with
  controllers 1, 2 and 3, on a single ring sliding down a rod (SPEC parts B, C: the source's
  Figure 8), one nominal run; :func:`rod_spread` the same over seeded runs that vary what the
  model is unsure of (``UNCERTAIN``), mean and standard deviation as the source's bars.
- :func:`ring_experiment`: single ring, four fixed configurations, and the detachments eq. 8
  picks with the source's four weight sets from a full and from an asymmetric ring, shed mid-run
  (the source's Figure 9).

**The single ring** is ``single_ring(paper_robot(), 1)``: a robot of one layer (the paper
robot's layer 1) whose body values are the preset's, i.e. trimmed neutrally buoyant with its own
six feathers, as the source's robot was (SPEC part B). The alternative, the two-layer robot with
layer 2's feathers absent (``111111,000000``, ``--layers-on 1``), would carry the body trimmed for
twelve feathers without six of them: 1.1 g heavy for 120 x 40 mm feathers, which on the rod adds
about a quarter of controller 1's thrust to the downward force, and with its centre of buoyancy
moved along the axis, so it pitches when horizontal: a set-up artefact, not the source's robot.
- :func:`options_experiment`: two layers from a horizontal start, option 1 (eq. 9) against
  option 2 (eq. 8 with [1, -1, -1]) (the source's Figure 10).

Choices where the source is silent: controller 3 is the weakest of the design study's twelve
controllers for the 120 x 40 mm feather; the rod tank is 1 m deep (the robot starts at the top);
free-swimming runs use an attitude-neutral trim (centre of buoyancy at the centre of gravity) so
that a horizontal start stays horizontal unless the feathers turn it, and start horizontal.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
from typing import TypedDict

import numpy as np
import xarray as xr

from featherstar.detachment import detach_for_controllability, detach_for_thrust
from featherstar.detachment.eq8 import SOURCE_FIG9_WEIGHTS
from featherstar.robot.configuration import Configuration
from featherstar.robot.description import paper_robot, single_ring
from featherstar.robot.layout import Robot
from featherstar.stroke import Stroke
from featherstar.swim.events import Event
from featherstar.swim.simulate import SwimOptions, summary, swim

#: The source's controllers [rise, fall, hold] s; 3 is chosen by :func:`controller3`.
CONTROLLERS = {"controller 1": (0.1, 0.5, 0.0), "controller 2": (0.1, 1.0, 1.0)}
#: Feathers [width, length] m: the optimised design and the same-area baseline.
FEATHERS = {"optimised 120x40": (0.040, 0.120), "baseline 192x25": (0.025, 0.192)}
ROD_TANK = (1.0, 1.0, 1.0)
NEUTRAL_TRIM = (0.0, 0.0, 0.0)
class _Uncertain(TypedDict):
    """The type of ``UNCERTAIN``: (low, high) of a uniform factor, or a normal's standard deviation."""

    servo_speed_scale: tuple[float, float]
    feather_drag_scale: tuple[float, float]
    body_drag_scale: tuple[float, float]
    start_tilt_deg: float


#: What the model is unsure of, drawn per seeded rod run (ours; the source does not say what
#: varied between its five repetitions): uniform factor ranges, and a normal start tilt.
UNCERTAIN: _Uncertain = {
    "servo_speed_scale": (0.8, 1.2),    # hobby-servo speed tolerance, slowed by the load in water: +-20 %
    "feather_drag_scale": (0.8, 1.2),   # Hoerner's flat-plate C_n against the source's unpublished CFD: +-20 %
    "body_drag_scale": (0.7, 1.3),      # the body's C_d = 1 estimate (docs/robot.md): +-30 %
    "start_tilt_deg": 3.0,              # standard deviation: the body threaded on the rod, a few degrees
}
#: Seeded runs per bar (the source: five repetitions).
SPREAD_RUNS = 5
#: The design study's controller grid (SPEC part A).
GRID = list(itertools.product((0.1, 0.5), (0.5, 1.0), (0.0, 0.5, 1.0)))


def with_feathers(robot: Robot, width: float, length: float, stroke: Stroke) -> Robot:
    """``robot`` with every layer's feather design and stroke replaced."""
    layers = tuple(dataclasses.replace(l, feather_width=width, feather_length=length, stroke=stroke)
                   for l in robot.layers)
    return dataclasses.replace(robot, layers=layers)


@functools.lru_cache(maxsize=4)
def controller3(servo: bool = False) -> tuple[float, float, float]:
    """The weakest grid controller for the 120 x 40 mm feather (mean thrust, feather simulator)."""
    from featherstar.swim.thrust import _feather_run

    thrusts = [_feather_run(0.040, 0.120, Stroke.from_deg(*c), servo)[2] for c in GRID]
    return GRID[int(np.argmin(thrusts))]


def model_robot(model=None) -> Robot:
    """The paper robot, with the ``[body]`` values of ``model`` (featherstar.model.Model) if any."""
    robot = paper_robot()
    return robot if model is None else dataclasses.replace(robot, body=model.apply_body(robot.body))


def model_options(model=None) -> dict:
    """SwimOptions fields for ``model`` (featherstar.model.Model or None), as ``swim --model-file``
    sets them: the feather simulator's model and the feathers' drag scale in the stream."""
    return {} if model is None else {"model": model, "feather_drag_scale": model.value("drag_scale", 1.0)}


def ring_configuration(robot: Robot, pattern: str = "111111") -> Configuration:
    """The single ring (layer 1 of ``robot``, see the module docstring) with slots ``pattern``."""
    return Configuration.parse(single_ring(robot, 1), pattern)


def rod_controllers() -> dict[str, tuple[float, float, float]]:
    """Controllers 1, 2 and 3 [rise, fall, hold] s."""
    ctrl = dict(CONTROLLERS)
    ctrl["controller 3"] = controller3(False)
    return ctrl


def _rod_run(w: float, l: float, c, duration: float, model=None, **opts) -> dict:
    """One rod run of feather ``w`` x ``l`` [m] with controller ``c`` [rise, fall, hold] s; ``opts``:
    SwimOptions fields; ``model``: a model file (its feather drag scale multiplies ``opts``')."""
    robot = with_feathers(model_robot(model), w, l, Stroke.from_deg(*c))
    extra = model_options(model)
    if extra:
        extra["feather_drag_scale"] *= opts.pop("feather_drag_scale", 1.0)
    opts |= extra
    ds = swim(ring_configuration(robot), SwimOptions(duration=duration, mode="rod", tank=ROD_TANK, **opts))
    s = summary(ds)
    return {"speed_m_s": s["mean_downward_speed_m_s"], "feather_thrust_N": s["layer_mean_thrust_N"][0],
            "remaining_drift": s["layer_remaining_drift"][0], "time_s": s["duration_s"], "stop": s["stop_reason"],
            "controller": list(c)}


def rod_experiment(servo: bool, duration: float = 60.0, feather_drag: str = "quasi-steady", model=None,
                   feathers: str = "tables") -> dict:
    """Mean downward speed [m/s] per feather design and controller, single ring on the rod
    (``model``: a model file, featherstar.model.Model, or None for the defaults; ``feathers``,
    ``feather_drag``: SwimOptions' feather model)."""
    return {(fname, cname): _rod_run(w, l, c, duration, model, servo=servo, feather_drag=feather_drag,
                                     feathers=feathers)
            for fname, (w, l) in FEATHERS.items() for cname, c in rod_controllers().items()}


def draw_uncertain(rng: np.random.Generator) -> dict:
    """One draw of ``UNCERTAIN`` (SwimOptions fields)."""
    out = {k: float(rng.uniform(*v)) for k, v in UNCERTAIN.items() if isinstance(v, tuple)}
    out["start_tilt_deg"] = float(rng.normal(0.0, UNCERTAIN["start_tilt_deg"]))
    return out


def rod_spread(duration: float = 60.0, feather_drag: str = "quasi-steady", runs: int = SPREAD_RUNS,
               seed: int = 8, model=None) -> dict:
    """Seeded rod runs with the servo model on, each drawing ``UNCERTAIN`` once (the same draw for
    every feather and controller, as one session of the source's repetitions would share them).

    Returns {(feather, controller): {speeds_m_s, mean_m_s, std_m_s (sample, ddof 1)}, "draws": [...]}.
    """
    rng = np.random.default_rng(seed)
    draws = [draw_uncertain(rng) for _ in range(runs)]
    out: dict = {"draws": draws}
    for fname, (w, l) in FEATHERS.items():
        for cname, c in rod_controllers().items():
            v = np.array([_rod_run(w, l, c, duration, model, servo=True, feather_drag=feather_drag, **d)["speed_m_s"]
                          for d in draws])
            out[(fname, cname)] = {"speeds_m_s": v.tolist(), "mean_m_s": float(v.mean()),
                                   "std_m_s": float(v.std(ddof=1)) if runs > 1 else 0.0}
    return out


#: Starts for Figure 9's eq. 8 picks (the source's are not given): the full ring, and one
#: asymmetric ring (slot 1 lost).
FIG9_STARTS = ("111111", "011111")


def fig9_picks(signed: bool = False) -> list[dict]:
    """Eq. 8 with the source's four weight sets from each of ``FIG9_STARTS`` on the single ring:
    [{panel, weights, start, shed (slot numbers), after}]."""
    ring = single_ring(paper_robot(), 1)
    out = []
    for start in FIG9_STARTS:
        for panel, wts in SOURCE_FIG9_WEIGHTS.items():
            res = detach_for_thrust(Configuration.parse(ring, start), wts, signed=signed)
            out.append({"panel": panel, "weights": list(wts), "start": start, "shed": [s for _, s in res.shed],
                        "after": str(res.after), "objective": res.value_after["objective"]})
    return out


def ring_experiment(duration: float = 25.0, signed: bool = False, model=None,
                    feather_drag: str = "quasi-steady", feathers: str = "tables",
                    servo: bool = False) -> tuple[dict[str, xr.Dataset], dict[str, xr.Dataset]]:
    """Single-ring runs: (fixed configurations, eq. 8 detachment runs), each name -> trajectory.

    Detachment runs start in the pick's start configuration and shed exactly eq. 8's feathers at
    0.4 x duration (10 ms apart, in slot order). ``model``: a model file or None;
    ``feather_drag``, ``feathers``, ``servo``: SwimOptions' feather model."""
    robot = model_robot(model)
    opts = SwimOptions(duration=duration, buoyancy_centre=NEUTRAL_TRIM, feather_drag=feather_drag,
                       feathers=feathers, servo=servo, **model_options(model))
    fixed = {s: swim(ring_configuration(robot, s), opts) for s in ("111111", "011011", "110011", "010101")}
    t = duration * 0.4
    detach = {}
    for pick in fig9_picks(signed):
        ev = [Event(t + 0.01 * k, "detach", 1, slot) for k, slot in enumerate(pick["shed"])]
        name = f"{pick['panel']} {pick['weights']} from {pick['start']}: shed {pick['shed'] or '-'} at {t:g} s"
        detach[name] = swim(ring_configuration(robot, pick["start"]), opts, ev)
    return fixed, detach


def options_experiment(start: str = "111111,011111", duration: float = 25.0,
                       trim: tuple[float, float, float] | None = NEUTRAL_TRIM, model=None,
                       feather_drag: str = "quasi-steady", feathers: str = "tables", servo: bool = False) -> dict:
    """Option 1 (eq. 9) vs option 2 (eq. 8 [1, -1, -1]) from ``start``, horizontal start
    (``model``: a model file or None; ``feather_drag``, ``feathers``, ``servo``: SwimOptions'
    feather model)."""
    robot = model_robot(model)
    c0 = Configuration.parse(robot, start)
    o1 = detach_for_controllability(c0, "paper").after
    o2 = detach_for_thrust(c0, (1.0, -1.0, -1.0)).after
    opts = SwimOptions(duration=duration, start="horizontal", buoyancy_centre=trim, feather_drag=feather_drag,
                       feathers=feathers, servo=servo, **model_options(model))
    runs = {f"start {c0}": swim(c0, opts), f"option 1 (eq. 9) {o1}": swim(o1, opts),
            f"option 2 (eq. 8) {o2}": swim(o2, opts)}
    s = {k: summary(v) for k, v in runs.items()}
    for k, v in runs.items():      # the acceleration phase: speed 2 s after the start
        s[k]["speed_at_2s_m_s"] = float(np.interp(2.0, v["time"].values, v["speed"].values))
    k1, k2 = list(runs)[1], list(runs)[2]
    return {"runs": runs, "summary": s, "option1": str(o1), "option2": str(o2),
            "speed_gain": s[k2]["mean_speed_m_s"] / s[k1]["mean_speed_m_s"] - 1.0,
            "early_speed_gain": s[k2]["speed_at_2s_m_s"] / s[k1]["speed_at_2s_m_s"] - 1.0,
            "displacement_gain": s[k2]["displacement_m"] / s[k1]["displacement_m"] - 1.0}
