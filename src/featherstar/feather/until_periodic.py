"""Run a feather simulation until it has settled (``--cycles auto``): more cycles until every
design's remaining drift (``featherstar.feather.periodic``) is under a tolerance."""

from __future__ import annotations

import dataclasses
import logging

import numpy as np

from featherstar.errors import require_int_at_least, require_positive
from featherstar.feather.periodic import DRIFT_TOLERANCE, MAX_AUTO_CYCLES, cycles_needed, estimate_drift
from featherstar.feather.simulate import SimulationOptions, simulate

log = logging.getLogger(__name__)


def simulate_until_periodic(feathers, strokes, options=None, tolerance: float = DRIFT_TOLERANCE,
                            max_cycles: int = MAX_AUTO_CYCLES, **kwargs):
    """``featherstar.feather.simulate`` with cycles chosen until every design's remaining drift is
    at most ``tolerance``; starts from the options' ``cycles`` (at least 3).

    Returns the last Dataset; its ``remaining_drift`` says how far each design got (a design still
    above ``tolerance`` at ``max_cycles`` is logged and flagged not periodic, not refused).

    Raises:
        ValueError: tolerance not > 0 or max_cycles < 3 (naming the value).
    """
    require_positive("periodic drift tolerance", tolerance)
    max_cycles = require_int_at_least("max cycles", max_cycles, 3)
    opts = dataclasses.replace(options or SimulationOptions(), **kwargs)
    cycles = min(max(opts.cycles, 3), max_cycles)
    while True:
        ds = simulate(feathers, strokes, dataclasses.replace(opts, cycles=cycles))
        means = np.atleast_2d(ds["cycle_mean_thrust"].values)
        ests = [estimate_drift(row) for row in means]
        nxt = max(cycles_needed(e, cycles, tolerance, max_cycles) for e in ests)
        if nxt <= cycles:
            worst = max(e.remaining_drift for e in ests)
            if worst > tolerance:
                log.warning("after %d cycles the remaining drift is still %.3g (tolerance %.3g)", cycles, worst,
                            tolerance)
            return ds
        log.info("remaining drift %.3g after %d cycles: running %d", max(e.remaining_drift for e in ests), cycles,
                 nxt)
        cycles = nxt
