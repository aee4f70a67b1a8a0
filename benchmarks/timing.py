"""The benchmarks' one timer: the best wall time of a few repeats (the least disturbed by other load)."""

from __future__ import annotations

import time
from typing import Any, Callable


def best_of(fn: Callable[[], Any], repeats: int = 3) -> tuple[float, Any]:
    """Call ``fn`` ``repeats`` times; return the shortest wall time [s] and the last result."""
    best, out = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out
