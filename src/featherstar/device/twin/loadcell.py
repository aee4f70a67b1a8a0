"""The rig's load cell in the twin: HX711 conversions (model or test pattern) and the tare."""

from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

#: The simavr harness's HX711 test pattern (hil/harness.c): value of conversion n.
HX_BASE, HX_STEP = 50000, 20000
#: Raw counts of the unloaded cell in the twin (what a tare removes).
TWIN_ZERO_COUNTS = 81234
#: The HX711's output range: 24-bit two's complement [counts].
_HX_MIN, _HX_MAX = -(1 << 23), (1 << 23) - 1


def hx711_pattern(n: int) -> int:
    """Value of the harness's simulated HX711 conversion ``n`` [counts]."""
    return HX_BASE + HX_STEP * ((n % 16) - 8)


class LoadCell:
    """HX711 conversions: ``mode`` "pattern" (the harness's) or "model": zero + (force + noise) x
    ``counts_per_newton``, with Gaussian noise of ``noise_n`` [N] from ``rng``."""

    def __init__(self, mode: str, noise_n: float, counts_per_newton: float, rng: np.random.Generator) -> None:
        self.mode, self.noise_n, self.counts_per_newton, self.rng = mode, noise_n, counts_per_newton, rng
        self.conversions = 0

    def convert(self, force: Callable[[], float]) -> tuple[int, int]:
        """The next conversion: (its number n, its value [counts]); ``force()`` [N] is the load now."""
        n = self.conversions
        self.conversions += 1
        if self.mode == "pattern":
            v = hx711_pattern(n)
        else:
            f = force() + self.noise_n * float(self.rng.standard_normal())
            v = TWIN_ZERO_COUNTS + int(round(f * self.counts_per_newton))
        return n, max(_HX_MIN, min(_HX_MAX, v))


@dataclasses.dataclass
class Tare:
    """A TARE under way: the mean of the next ``n`` conversions becomes the zero ``offset`` [counts]."""

    offset: int = 0
    left: int = 0
    n: int = 0
    total: int = 0
    seq: int = 0

    def start(self, n: int, seq: int) -> None:
        self.n = self.left = n
        self.total = 0
        self.seq = seq

    def add(self, raw: int) -> bool:
        """Count conversion ``raw``; True when it was the last one (``offset`` is then new)."""
        if not self.left:
            return False
        self.total += raw
        self.left -= 1
        if self.left:
            return False
        self.offset = int(self.total / self.n)
        return True
