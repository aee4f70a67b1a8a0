"""The board's periodic jobs (servo frames, HX711 conversions) in time order."""

from __future__ import annotations

import heapq
import math


class Clock:
    """Jobs due at board times [s] since boot; ties go in the order they were scheduled."""

    def __init__(self) -> None:
        self._jobs: list[tuple[float, int, str]] = []  # (time, order, kind)
        self._order = 0

    def schedule(self, t: float, kind: str) -> None:
        """Run job ``kind`` at time ``t`` [s]."""
        self._order += 1
        heapq.heappush(self._jobs, (t, self._order, kind))

    def next_time(self) -> float:
        """Time [s] of the next job (inf when none)."""
        return self._jobs[0][0] if self._jobs else math.inf

    def pop(self) -> str:
        """Remove the next job; returns its kind."""
        return heapq.heappop(self._jobs)[2]
