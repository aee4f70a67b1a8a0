"""Fixed-step classical RK4 for every compiled model, its stability limits, and segment steps.

A model supplies a compiled right-hand side ``rhs(t, y, dy, args)`` that writes dy/dt of the
state y (nstate,) at time t [s] into dy (nstate,); ``args`` is a tuple of whatever else the model
needs, passed through unchanged. ``make_step(rhs)`` compiles the RK4 step of that model. It is a
closure over the jitted rhs, so numba compiles the model into the step (no call through a
function pointer) and caches it; passing rhs as an argument instead would stop numba caching
every function that calls the step.

Event-segmented stepping: a run is cut where an input jumps (a stroke's corners, a swim's
events) and each segment gets a whole number of equal steps (``segment_steps``), so that every
jump falls on a step boundary and RK4 keeps its fourth order.
"""

from __future__ import annotations

import math
from typing import Callable, Sequence

from featherstar.integrate.fastmath import FASTMATH

#: |h lambda| up to which RK4 is stable for an eigenvalue lambda on the imaginary axis (an
#: undamped oscillation): 2 sqrt(2) = 2.828, taken as 2.83 (step rules keep a margin below it).
IMAGINARY_AXIS_LIMIT = 2.83
#: -h lambda up to which RK4 is stable for a real negative eigenvalue lambda (an overdamped
#: mode): 2.785, taken as 2.78.
REAL_AXIS_LIMIT = 2.78

#: Rows of the RK4 work array (5, nstate): the four stage derivatives and the stage state.
K1, K2, K3, K4, STAGE = range(5)
N_WORK_ROWS = 5


def make_step(rhs: Callable) -> Callable:
    """The compiled RK4 step of the right-hand side ``rhs(t, y, dy, args)``.

    The step ``step(t, h, y, k, args) -> bool`` advances y (nstate,) in place by one step of h [s]
    from time t [s]. k: (N_WORK_ROWS, nstate) work array whose row K1 holds rhs at (t, y) on entry
    (the caller evaluates it, so that it can read the model's outputs at the step's start).
    Returns False if a component of the new y is not finite.
    """
    import numba  # here, so that the step rules above import without the compiler


    @numba.njit(cache=True, fastmath=FASTMATH)
    def step(t, h, y, k, args):
        nstate = y.shape[0]
        # The three stages in a loop, so that the model's rhs has one call site (LLVM inlines it
        # once, not three times: less to compile, the same arithmetic).
        for stage in range(3):
            c = 1.0 if stage == 2 else 0.5
            for i in range(nstate):
                k[STAGE, i] = y[i] + c * h * k[K1 + stage, i]
            rhs(t + c * h, k[STAGE], k[K2 + stage], args)
        finite = True
        for i in range(nstate):
            y[i] += h / 6.0 * (k[K1, i] + 2.0 * k[K2, i] + 2.0 * k[K3, i] + k[K4, i])
            if not math.isfinite(y[i]):
                finite = False
        return finite

    return step


def segment_steps(durations: Sequence[float], h: float) -> list[int]:
    """Whole number of steps of at most h [s] in each segment of the given durations [s] (0 for
    an empty segment), so that every segment boundary falls on a step boundary."""
    return [math.ceil(T / h) if T > 0 else 0 for T in durations]
