"""Has a flapping feather settled? The remaining drift of its cycle means, and running until it has.

A soft feather's cycle-mean thrust approaches its periodic value roughly geometrically: the
change from cycle to cycle shrinks by a ratio r per cycle (its slowest mode's decay over one
period). Two cycle means within 1 % of each other say little when r is near 1: the 192 x 25 mm
feather with controller 1 drifts 0.37 % per cycle at cycle 10 and still has about 0.65 % to go.
So a run is judged by the **remaining drift**, the estimated distance of the last cycle mean from
the limit, relative to the limit:

- Aitken's delta-squared on the last three cycle means x0, x1, x2 (differences d1 = x1 - x0,
  d2 = x2 - x1, ratio r = d2 / d1): limit L = x2 + d2 r / (1 - r), remaining drift
  |x2 - L| / |L| = |d2 r / (1 - r)| / |L|. Exact for a geometric sequence.
- r is taken from the last two ratios of the last four means when there are four (their mean,
  if both are in (-1, 1)), which damps the effect of one noisy cycle.
- |r| >= 1 (not converging, or growing): the drift is infinite (not periodic).
- Exactly equal means: drift 0. Two cycles only: the last relative change, no extrapolation;
  one cycle: infinite.

``featherstar.feather.until_periodic.simulate_until_periodic`` (``--cycles auto``) reruns the
simulation with more cycles until every design's remaining drift is under a tolerance (default
0.5 %), predicting the cycles needed from r (``cycles_needed``: k more cycles shrink the drift by
|r|^k), capped at ``max_cycles``. This module only judges cycle means, so the simulation can
import it without a circle.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

#: Default tolerance of ``--cycles auto`` and of the ``periodic`` flag: remaining drift 0.5 %.
DRIFT_TOLERANCE = 0.005
#: Default cap on the cycles ``--cycles auto`` may run.
MAX_AUTO_CYCLES = 80
#: Extra cycles beyond the predicted count (the ratio is itself estimated from a few cycles).
CYCLE_MARGIN = 2


@dataclasses.dataclass(frozen=True)
class DriftEstimate:
    """Remaining drift of a sequence of cycle means.

    Attributes:
        limit: estimated periodic value (same unit as the means, e.g. N).
        remaining_drift: |last mean - limit| / |limit| (dimensionless; inf when not converging).
        ratio: estimated ratio of successive changes (NaN when unknown).
        method: ``aitken``, ``last change``, ``exact`` (equal means) or ``none``.
    """

    limit: float
    remaining_drift: float
    ratio: float
    method: str


def estimate_drift(cycle_means) -> DriftEstimate:
    """Remaining drift of ``cycle_means`` (n,) (module docstring)."""
    x = np.asarray(cycle_means, dtype=float).ravel()
    if x.size == 0 or not np.all(np.isfinite(x)):
        return DriftEstimate(float("nan"), math.inf, float("nan"), "none")
    last = float(x[-1])
    if x.size == 1:
        return DriftEstimate(last, math.inf, float("nan"), "none")
    d = np.diff(x)
    scale = max(abs(last), 1e-300)
    if x.size == 2 or d[-2] == 0.0:
        if d[-1] == 0.0:
            return DriftEstimate(last, 0.0, 0.0, "exact")
        return DriftEstimate(last, abs(d[-1]) / scale, float("nan"), "last change")
    r = float(d[-1] / d[-2])
    if x.size >= 4 and d[-3] != 0.0:
        r_prev = float(d[-2] / d[-3])
        if abs(r) < 1.0 and abs(r_prev) < 1.0:
            r = 0.5 * (r + r_prev)
    if not abs(r) < 1.0:
        return DriftEstimate(last, math.inf, r, "aitken")
    tail = float(d[-1]) * r / (1.0 - r)
    limit = last + tail
    return DriftEstimate(limit, abs(tail) / max(abs(limit), 1e-300), r, "aitken")


def remaining_drift(cycle_means: np.ndarray) -> np.ndarray:
    """Remaining drift (...,) of cycle means (..., cycles), one estimate per leading index."""
    a = np.asarray(cycle_means, dtype=float)
    flat = a.reshape(-1, a.shape[-1])
    out = np.array([estimate_drift(row).remaining_drift for row in flat])
    return out.reshape(a.shape[:-1])


def cycles_needed(est: DriftEstimate, cycles: int, tolerance: float, max_cycles: int) -> int:
    """Cycles to run next for a design at ``cycles`` with estimate ``est`` (at most ``max_cycles``)."""
    if est.remaining_drift <= tolerance:
        return cycles
    r = abs(est.ratio)
    if math.isfinite(est.remaining_drift) and 0.0 < r < 1.0:
        more = math.ceil(math.log(tolerance / est.remaining_drift) / math.log(r)) + CYCLE_MARGIN
    else:
        more = cycles                      # no usable ratio: double
    return min(max_cycles, cycles + max(more, 1))
