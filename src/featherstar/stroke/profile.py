"""Stroke parameters and the commanded root angle as a function of time."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from featherstar.constants import MAX_STROKE_AMPLITUDE_DEG
from featherstar.errors import require_choice, require_in_range, require_nonnegative, require_positive
from featherstar.stroke.shapes import SHAPES


@dataclasses.dataclass(frozen=True)
class Stroke:
    """A rise-hold-fall-hold stroke.

    Attributes:
        rise: duration of the power stroke 0 -> amplitude [s], > 0.
        fall: duration of the return stroke amplitude -> 0 [s], > 0.
        hold: hold after each ramp [s], >= 0 (the source holds after both strokes).
        amplitude: stroke amplitude [rad], in [0, pi/2]; the mechanism's maximum is 40 deg.
        shape: ``"cosine"`` (default) or ``"linear"`` ramps.
    """

    rise: float
    fall: float
    hold: float
    amplitude: float = math.radians(MAX_STROKE_AMPLITUDE_DEG)
    shape: str = "cosine"

    def __post_init__(self) -> None:
        object.__setattr__(self, "rise", require_positive("stroke rise time", self.rise, "s"))
        object.__setattr__(self, "fall", require_positive("stroke fall time", self.fall, "s"))
        object.__setattr__(self, "hold", require_nonnegative("stroke hold time", self.hold, "s"))
        amp = require_in_range("stroke amplitude", math.degrees(self.amplitude), 0.0, 90.0, "deg")
        object.__setattr__(self, "amplitude", math.radians(amp))
        require_choice("stroke shape", self.shape, SHAPES)

    @classmethod
    def from_deg(cls, rise: float, fall: float, hold: float, amplitude_deg: float = MAX_STROKE_AMPLITUDE_DEG,
                 shape: str = "cosine") -> "Stroke":
        """Build a stroke with its amplitude given in degrees."""
        amp = require_in_range("stroke amplitude", amplitude_deg, 0.0, 90.0, "deg")
        return cls(rise, fall, hold, math.radians(amp), shape)

    @property
    def period(self) -> float:
        """Stroke period [s] = rise + fall + 2 hold."""
        return self.rise + self.fall + 2.0 * self.hold

    @property
    def shape_code(self) -> int:
        return SHAPES[self.shape]


def stroke_angle_rate(stroke: Stroke, t) -> tuple[np.ndarray, np.ndarray]:
    """Commanded root angle [rad] and rate [rad/s] at times ``t`` [s] (any shape)."""
    from featherstar.stroke.compiled import _angle_rate_array

    t = np.asarray(t, dtype=float)
    a, r = _angle_rate_array(t.ravel(), stroke.rise, stroke.fall, stroke.hold, stroke.amplitude,
                             stroke.shape_code)
    return a.reshape(t.shape), r.reshape(t.shape)


def stroke_angle(stroke: Stroke, t) -> np.ndarray:
    """Commanded root angle [rad] at times ``t`` [s] (any shape)."""
    return stroke_angle_rate(stroke, t)[0]


#: The compiled profile's names, still importable from here (they live in stroke.compiled).
_COMPILED = ("segment_angle_rate_acc", "stroke_segment", "angle_rate_acc_scalar", "angle_rate_scalar")


def __getattr__(name: str):
    if name in _COMPILED:
        from featherstar.stroke import compiled

        return getattr(compiled, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
