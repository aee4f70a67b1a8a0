"""Work estimates: refuse, before it starts, a run that would take hours or exhaust memory.

A run's cost is counted in integration steps of a 10-element feather chain (about 15 us each on
one core of a 2024 laptop-class CPU, ``benchmarks/bench_feather.py``); a chain of N elements costs
(N / 10)^2 such steps per step (the mass-matrix solve: measured 15, 52 and 309 us per step at
N = 10, 40, 80). A swim step counts as one. The limit is ``--max-steps`` on every simulating
command; the default is a few minutes of work.

Light at import: the simulators are imported inside the functions.
"""

from __future__ import annotations

import math
from typing import Iterable

#: Default ceiling on a run's estimated steps (``--max-steps`` raises it): 2e7 ten-element steps,
#: about 5 minutes on one core. The source's p* at 10 cycles is about 3e3 steps, its 384-design
#: grid about 3e6.
DEFAULT_MAX_STEPS = 20_000_000
#: Designs whose time steps are computed one by one; beyond, a sample of this many is scaled up.
SAMPLE_DESIGNS = 2000


def feather_steps(feather, stroke, opts) -> float:
    """Estimated steps of one feather design: its plan's (``featherstar.feather.plan``, the same the
    simulation runs), in steps of a REFERENCE_ELEMENTS chain."""
    from featherstar.feather.plan import plan_design

    return plan_design(feather, stroke, opts).work


def batch_steps(designs: Iterable[tuple], count: int | None = None) -> float:
    """Estimated steps of many (feather, stroke, opts) designs; with ``count`` (the total number)
    the designs given are a sample of it."""
    designs = list(designs)
    if not designs:
        return 0.0
    total = sum(feather_steps(*d) for d in designs)
    return total if count is None else total * count / len(designs)


def check_work(steps: float, limit: int, what: str, detail: str = "") -> None:
    """Raise ValueError before a run whose estimated ``steps`` exceed ``limit`` (``--max-steps``);
    ``detail`` names the options that set the work (e.g. "--duration 2 s at --dt 1e-09 s")."""
    if not math.isfinite(steps) or steps > limit:
        raise ValueError(f"{what}{' (' + detail + ')' if detail else ''} would take about {steps:.3g} "
                         f"integration steps, more than --max-steps "
                         f"{limit:g}; shorten the run or raise --max-steps if you mean it")
