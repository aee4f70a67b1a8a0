"""Detachment planning: which feathers to shed, and when, to get closest to a goal.

Greedy search over (time, layer, slot) candidates with the swimming simulator as the model:
candidate times are ``n_times`` evenly spaced instants in [0, duration) (t = 0 sheds before the
start); each round adds the one detachment that most reduces the miss, up to ``max_detach``
rounds, stopping when nothing helps enough. Goal: a point (miss = closest approach of the path,
m) or a heading (miss = angle between the final direction of travel in the horizontal plane and
the heading, deg).

Shedding is irreversible, so a detachment is taken only for a reason: it must reduce the miss by
at least ``min_gain`` times the miss before it (default ``MIN_GAIN`` = 5 %). The best candidate
that fell short is kept in ``Plan.declined`` so a user sees what was refused and why.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from typing import Callable

import numpy as np
import xarray as xr

from featherstar.errors import require_int_at_least
from featherstar.robot.configuration import Configuration
from featherstar.swim.events import Event
from featherstar.swim.simulate import SwimOptions, swim

log = logging.getLogger(__name__)

#: Default least gain of one detachment, as a fraction of the miss before it: a few per cent, so
#: that a feather is not thrown away for a change smaller than the model's own uncertainty.
MIN_GAIN = 0.05


@dataclasses.dataclass(frozen=True)
class Plan:
    """A detachment plan.

    Attributes:
        shed_at_start: (layer, slot) numbers (1-based) shed before the run.
        events: detach events during the run.
        miss: miss of the planned run (m for a point goal, deg for a heading).
        miss_without: miss with no detachment.
        trajectory: the planned run's Dataset; n_simulations: runs used.
        min_gain: least relative gain a detachment needed.
        declined: the best candidate refused for gaining too little, as {time_s, layer, slot,
            miss, gain} (gain relative to the miss before it), or None.
    """

    shed_at_start: list[tuple[int, int]]
    events: list[Event]
    miss: float
    miss_without: float
    trajectory: xr.Dataset
    n_simulations: int
    min_gain: float = MIN_GAIN
    declined: dict | None = None


def point_miss(goal) -> Callable[[xr.Dataset], float]:
    """Closest approach of the path to ``goal`` (3,) [m]."""
    g = np.asarray(goal, dtype=float)
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise ValueError(f"goal must be three finite numbers X,Y,Z in m, got {goal!r}")
    return lambda ds: float(np.min(np.linalg.norm(ds["position"].values - g, axis=1)))


def heading_miss(heading_deg: float) -> Callable[[xr.Dataset], float]:
    """Angle [deg] between the final horizontal direction of travel and ``heading_deg``."""
    if not math.isfinite(float(heading_deg)):
        raise ValueError(f"heading must be a finite number in deg, got {heading_deg!r}")
    target = math.radians(float(heading_deg))

    def miss(ds: xr.Dataset) -> float:
        v = ds["velocity_world"].values[-max(2, len(ds.time) // 10):].mean(axis=0)
        if math.hypot(v[0], v[1]) < 1e-9:
            return 180.0
        d = math.atan2(v[1], v[0]) - target
        return abs(math.degrees(math.atan2(math.sin(d), math.cos(d))))
    return miss


def plan(config: Configuration, miss: Callable[[xr.Dataset], float], options: SwimOptions | None = None,
         max_detach: int = 2, n_times: int = 4, progress: Callable[[int, int], None] | None = None,
         min_gain: float = MIN_GAIN) -> Plan:
    """Greedy detachment plan for ``config`` (see module docstring)."""
    opts = options or SwimOptions()
    if not (math.isfinite(float(min_gain)) and 0.0 <= float(min_gain) < 1.0):
        raise ValueError(f"least gain per detachment must be a fraction in [0, 1) of the miss, got {min_gain!r}")
    max_detach = require_int_at_least("max detachments", max_detach, 0)
    if max_detach > config.n_attached:
        raise ValueError(f"max detachments {max_detach} is more than the {config.n_attached} attached feathers")
    n_times = require_int_at_least("candidate times", n_times, 1)
    times = [opts.duration * i / n_times for i in range(n_times)]

    def run(start, events):
        c = config.shed(start) if start else config
        return swim(c, opts, events)

    best_ds = run([], [])
    best = base = miss(best_ds)
    start: list[tuple[int, int]] = []
    events: list[Event] = []
    n_sim = 1
    declined = None
    for round_ in range(max_detach):
        used = set(start) | {(e.layer, e.slot) for e in events}
        cands = [(t, p) for t in times
                 for p, a in zip(config.robot.slot_numbers, config.attached) if a and p not in used]
        cand_best, cand = best, None
        for k, (t, p) in enumerate(cands):
            s2, e2 = (start + [p], events) if t == 0 else (start, events + [Event(t, "detach", p[0], p[1])])
            ds = run(s2, e2)
            n_sim += 1
            m = miss(ds)
            if m < cand_best - 1e-12:
                cand_best, cand = m, (s2, e2, ds, t, p)
            if progress:
                progress(k + 1, len(cands))
        if cand is None:
            break
        gain = (best - cand_best) / best if best > 0 else 0.0
        if gain < min_gain:
            declined = {"time_s": cand[3], "layer": cand[4][0], "slot": cand[4][1], "miss": cand_best, "gain": gain}
            log.info("plan round %d: best shed gains %.3g of the miss, under %.3g: stop", round_ + 1, gain, min_gain)
            break
        best, best_ds = cand_best, cand[2]
        start, events = cand[0], cand[1]
        log.info("plan round %d: miss %.4g", round_ + 1, best)
    return Plan(shed_at_start=start, events=sorted(events, key=lambda e: e.time), miss=best, miss_without=base,
                trajectory=best_ds, n_simulations=n_sim, min_gain=float(min_gain), declined=declined)
