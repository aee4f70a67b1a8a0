"""The source's swimming experiments, as functions returning their runs and numbers.

- :func:`rod_experiment`: optimised 120 x 40 mm feathers against the 192 x 25 mm baseline with
  controllers 1, 2 and 3, on the two-layer robot sliding down a rod (SPEC part C).
- :func:`ring_experiment`: single ring, four fixed configurations and four detachment runs
  (the source's Figure 9).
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

import numpy as np
import xarray as xr

from featherstar.detachment import detach_for_controllability, detach_for_thrust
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


def rod_experiment(servo: bool, duration: float = 60.0, feather_drag: str = "quasi-steady") -> dict:
    """Mean downward speed [m/s] per feather design and controller on the rod."""
    ctrl = dict(CONTROLLERS)
    ctrl["controller 3"] = controller3(False)
    out = {}
    for fname, (w, l) in FEATHERS.items():
        for cname, c in ctrl.items():
            robot = with_feathers(paper_robot(), w, l, Stroke.from_deg(*c))
            ds = swim(Configuration.full(robot), SwimOptions(duration=duration, mode="rod", servo=servo,
                                                             tank=ROD_TANK, feather_drag=feather_drag))
            s = summary(ds)
            out[(fname, cname)] = {"speed_m_s": s["mean_downward_speed_m_s"], "feather_thrust_N": s["layer_mean_thrust_N"][0],
                                   "time_s": s["duration_s"], "stop": s["stop_reason"], "controller": list(c)}
    return out


def ring_experiment(duration: float = 25.0) -> tuple[dict[str, xr.Dataset], dict[str, xr.Dataset]]:
    """Single-ring runs: (fixed configurations, detachment runs), each name -> trajectory."""
    ring = single_ring(paper_robot(), 1)
    opts = SwimOptions(duration=duration, buoyancy_centre=NEUTRAL_TRIM)
    fixed = {s: swim(Configuration.parse(ring, s), opts) for s in ("111111", "011011", "110011", "010101")}
    t = duration * 0.4
    runs = {
        f"111111, shed 1 at {t:g} s": ("111111", [Event(t, "detach", 1, 1)]),
        f"111111, shed 1 and 4 at {t:g} s": ("111111", [Event(t, "detach", 1, 1), Event(t + 0.01, "detach", 1, 4)]),
        f"011111, shed 4 at {t:g} s": ("011111", [Event(t, "detach", 1, 4)]),
        f"111111, shed 3 and 4 at {t:g} s": ("111111", [Event(t, "detach", 1, 3), Event(t + 0.01, "detach", 1, 4)]),
    }
    detach = {k: swim(Configuration.parse(ring, s), opts, ev) for k, (s, ev) in runs.items()}
    return fixed, detach


def options_experiment(start: str = "111111,011111", duration: float = 25.0,
                       trim: tuple[float, float, float] | None = NEUTRAL_TRIM) -> dict:
    """Option 1 (eq. 9) vs option 2 (eq. 8 [1, -1, -1]) from ``start``, horizontal start."""
    robot = paper_robot()
    c0 = Configuration.parse(robot, start)
    o1 = detach_for_controllability(c0, "paper").after
    o2 = detach_for_thrust(c0, (1.0, -1.0, -1.0)).after
    opts = SwimOptions(duration=duration, start="horizontal", buoyancy_centre=trim)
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
