"""A sweep's grid: named axes of values (edge units), their Cartesian product, and the paper's grid."""

from __future__ import annotations

import dataclasses
import itertools
import math
from typing import Any, Iterator

from featherstar.design.parameters import PARAMETERS
from featherstar.sweep.options import SweepOptions


@dataclasses.dataclass(frozen=True)
class Axis:
    """One swept parameter: its edge name (e.g. ``width_mm``) and its values in that unit."""

    name: str
    values: tuple

    def __post_init__(self) -> None:
        if self.name not in PARAMETERS:
            raise ValueError(f"unknown grid parameter {self.name!r}; known: {', '.join(PARAMETERS)}")
        if not self.values:
            raise ValueError(f"grid.{self.name}: needs at least one value, got an empty list")
        checked = tuple(PARAMETERS[self.name].validate(v, f"grid.{self.name}") for v in self.values)
        if len(set(checked)) != len(checked):
            raise ValueError(f"grid.{self.name}: values must be distinct, got {list(self.values)}")
        object.__setattr__(self, "values", checked)


@dataclasses.dataclass(frozen=True)
class Grid:
    """The Cartesian product of ``axes`` (dataset dimensions, in this order) with ``fixed`` values.

    Attributes:
        axes: swept parameters, each with >= 1 value.
        fixed: edge-unit values of parameters held constant (override the options' defaults).
    """

    axes: tuple[Axis, ...]
    fixed: tuple[tuple[str, Any], ...] = ()

    def __post_init__(self) -> None:
        names = [a.name for a in self.axes]
        if len(set(names)) != len(names):
            raise ValueError(f"grid parameters must be distinct, got {names}")
        for name, value in self.fixed:
            if name not in PARAMETERS:
                raise ValueError(f"unknown fixed parameter {name!r}; known: {', '.join(PARAMETERS)}")
            if name in names:
                raise ValueError(f"grid.{name} is both swept and fixed")
            PARAMETERS[name].validate(value, f"grid.{name}")

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(a.values) for a in self.axes)

    @property
    def size(self) -> int:
        return math.prod(self.shape)

    def base_values(self, options: SweepOptions) -> dict[str, Any]:
        """Values of every parameter not swept (options' defaults overridden by ``fixed``)."""
        return options.defaults() | dict(self.fixed)

    def points(self, options: SweepOptions) -> Iterator[dict[str, Any]]:
        """Every design's full parameter values (edge units), in C order over ``axes`` (lazy)."""
        base = self.base_values(options)
        for combo in itertools.product(*(a.values for a in self.axes)):
            yield base | dict(zip(self.names, combo))


def paper_grid() -> Grid:
    """The source's design study: w 15..50 mm step 5, l 80..140 step 20, rise {0.1, 0.5} s,
    fall {0.5, 1} s, hold {0, 0.5, 1} s: 32 geometries x 12 controllers = 384 designs."""
    return Grid(axes=(
        Axis("width_mm", tuple(float(w) for w in range(15, 51, 5))),
        Axis("length_mm", (80.0, 100.0, 120.0, 140.0)),
        Axis("rise_s", (0.1, 0.5)),
        Axis("fall_s", (0.5, 1.0)),
        Axis("hold_s", (0.0, 0.5, 1.0)),
    ))
