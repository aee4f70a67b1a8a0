"""The optimiser's search space: bounds on edge-unit parameters, mapped to the unit cube.

Defaults are the source's design-study ranges (w 15-50 mm, l 80-140 mm, rise 0.1-0.5 s,
fall 0.5-1 s, hold 0-1 s); amplitude (optional) 10-40 deg, 40 deg being the mechanism's maximum
(SPEC part A), and thickness (optional) 0.2-0.8 mm (half to twice the source's 0.4 mm sheet, our
choice). CMA-ES searches x in [0, 1]^d (one scale for every parameter); ``decode`` maps back and
rounds to ``DECIMALS`` places so equal points give equal store keys.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from featherstar.constants import MAX_STROKE_AMPLITUDE_DEG
from featherstar.design.parameters import PARAMETERS
from featherstar.optimize.defaults import DEFAULT_BOUNDS, DEFAULT_VARIABLES, OPTIONAL_VARIABLES

#: Decimal places of decoded values (1e-4 mm, 1e-4 s, 1e-4 deg): far below any physical effect.
DECIMALS = 4


@dataclasses.dataclass(frozen=True)
class Bound:
    """One optimised parameter: edge name and its closed interval [low, high] (edge units)."""

    name: str
    low: float
    high: float

    def __post_init__(self) -> None:
        if self.name not in DEFAULT_BOUNDS:
            raise ValueError(f"cannot optimise {self.name!r}; choose from {', '.join(DEFAULT_BOUNDS)}")
        p = PARAMETERS[self.name]
        lo = p.validate(self.low, f"bounds.{self.name} low")
        hi = p.validate(self.high, f"bounds.{self.name} high")
        if not lo < hi:
            raise ValueError(f"bounds.{self.name}: low must be < high, got [{self.low!r}, {self.high!r}]")
        if self.name == "amplitude_deg" and hi > MAX_STROKE_AMPLITUDE_DEG:
            raise ValueError(f"bounds.amplitude_deg: high {self.high!r} exceeds the mechanism's "
                             f"{MAX_STROKE_AMPLITUDE_DEG:g} deg maximum")
        object.__setattr__(self, "low", float(lo))
        object.__setattr__(self, "high", float(hi))


@dataclasses.dataclass(frozen=True)
class SearchSpace:
    """Bounds of the optimised parameters (others take the sweep options' defaults)."""

    bounds: tuple[Bound, ...]

    def __post_init__(self) -> None:
        names = [b.name for b in self.bounds]
        if not names or len(set(names)) != len(names):
            raise ValueError(f"optimised parameters must be distinct and at least one, got {names}")

    @classmethod
    def default(cls, vary: tuple[str, ...] = (), overrides: dict[str, tuple[float, float]] | None = None
                ) -> "SearchSpace":
        """The default space plus ``vary`` (e.g. ("amplitude_deg",)), bounds replaced by ``overrides``."""
        overrides = overrides or {}
        for name in vary:
            if name not in OPTIONAL_VARIABLES:
                raise ValueError(f"--vary {name!r}: choose from {', '.join(OPTIONAL_VARIABLES)}")
        for name in overrides:
            if name not in DEFAULT_BOUNDS:
                raise ValueError(f"--bound {name!r}: unknown parameter; choose from {', '.join(DEFAULT_BOUNDS)}")
        names = list(DEFAULT_VARIABLES) + [v for v in vary if v not in DEFAULT_VARIABLES]
        names += [n for n in overrides if n not in names]
        return cls(tuple(Bound(n, *overrides.get(n, DEFAULT_BOUNDS[n])) for n in names))

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(b.name for b in self.bounds)

    @property
    def dimension(self) -> int:
        return len(self.bounds)

    def decode(self, x) -> dict[str, float]:
        """Edge-unit values of a unit-cube point ``x`` (d,), clipped to the bounds and rounded."""
        x = np.clip(np.asarray(x, float), 0.0, 1.0)
        return {b.name: round(float(b.low + xi * (b.high - b.low)), DECIMALS) for b, xi in zip(self.bounds, x)}

    def encode(self, values: dict[str, Any]) -> np.ndarray:
        """Unit-cube point (d,) of edge-unit ``values`` (clipped to the bounds)."""
        return np.clip([(float(values[b.name]) - b.low) / (b.high - b.low) for b in self.bounds], 0.0, 1.0)
