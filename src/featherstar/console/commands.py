"""Checks of what a page (or a mission file) asks for, before anything reaches the board.

Page messages are JSON objects; every value is checked for its type and range here, and a
refusal is a ValueError that names the value and the reason, which the page shows. The driver and
the board check again (the board's own range checks stay); these checks make sure that input the
host can already tell is wrong is never sent.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Any

from featherstar.constants import MAX_STROKE_AMPLITUDE_DEG
from featherstar.device.limits import (
    N_LAYERS,
    N_SLOTS,
    PERIOD_MAX_MS,
    PULSE_HARD_MAX_MS,
    RISE_MIN_MS,
)
from featherstar.stroke.shapes import SHAPES

if TYPE_CHECKING:  # featherstar.stroke's profile imports numpy: `device mission --help` must not (issue 14)
    from featherstar.stroke import Stroke

#: The board's longest stroke period [s] (SET_STROKE: rise + fall + 2 hold).
MAX_PERIOD_S = PERIOD_MAX_MS / 1000.0
#: Shortest ramp the board takes [s] (the wire carries whole milliseconds).
MIN_RAMP_S = RISE_MIN_MS / 1000.0


def number(name: str, value: Any, low: float, high: float, unit: str = "") -> float:
    """A JSON number (not a bool or a string) in [low, high]; ValueError naming it otherwise."""
    u = f" {unit}" if unit else ""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name} must be a number{u}, got {value!r}")
    if not low <= value <= high:
        raise ValueError(f"{name} must be in [{low:g}, {high:g}]{u}, got {value!r}")
    return float(value)


def integer(name: str, value: Any, low: int, high: int) -> int:
    """A JSON integer in [low, high]; ValueError naming it otherwise."""
    if isinstance(value, bool) or not isinstance(value, int) and not (isinstance(value, float) and value.is_integer()):
        raise ValueError(f"{name} must be an integer in {low}..{high}, got {value!r}")
    if not low <= value <= high:
        raise ValueError(f"{name} must be in {low}..{high}, got {value!r}")
    return int(value)


def layer(value: Any) -> int:
    return integer("layer", value, 1, N_LAYERS)


def slot(value: Any) -> int:
    return integer("slot", value, 1, N_SLOTS)


def layers(value: Any) -> tuple[int, ...]:
    """A non-empty list of distinct layer numbers."""
    if not isinstance(value, list) or not value:
        raise ValueError(f"layers must be a non-empty list of layer numbers 1..{N_LAYERS}, got {value!r}")
    out = tuple(sorted({layer(v) for v in value}))
    if len(out) != len(value):
        raise ValueError(f"layers must not repeat a layer, got {value!r}")
    return out


def pulse_ms(value: Any) -> int | None:
    """An optional detach pulse [ms] (None: the board's default)."""
    return None if value is None else integer("detach pulse (ms)", value, 1, PULSE_HARD_MAX_MS)


@dataclasses.dataclass(frozen=True)
class StrokeRequest:
    """A stroke the page asked for: the stroke, its servo offset [deg] and direction, and the
    preset it came from (None for a custom one)."""

    stroke: Stroke
    offset_deg: float = 0.0
    direction: int = 1
    preset: int | None = None

    def as_dict(self) -> dict:
        s = self.stroke
        return {"rise_s": s.rise, "fall_s": s.fall, "hold_s": s.hold, "amplitude_deg": math.degrees(s.amplitude),
                "shape": s.shape, "offset_deg": self.offset_deg, "direction": self.direction,
                "preset": self.preset, "period_s": s.period}


def stroke_request(msg: dict, presets: dict[int, tuple[float, float, float]]) -> StrokeRequest:
    """The stroke of a ``set_stroke`` message: ``preset`` (1, 2, 3: the report's controllers, with
    ``amplitude_deg`` optional) or ``rise_s``, ``fall_s``, ``hold_s``, ``amplitude_deg``, and
    optionally ``shape``, ``offset_deg``, ``direction``."""
    allowed = {"type", "id", "layer", "preset", "rise_s", "fall_s", "hold_s", "amplitude_deg", "shape",
               "offset_deg", "direction"}
    unknown = sorted(set(msg) - allowed)
    if unknown:
        raise ValueError(f"unknown stroke field {unknown[0]!r}; allowed: {sorted(allowed - {'type', 'id'})}")
    amp = number("stroke amplitude", msg.get("amplitude_deg", MAX_STROKE_AMPLITUDE_DEG), 0.0,
                 MAX_STROKE_AMPLITUDE_DEG, "deg")
    preset = msg.get("preset")
    if preset is not None:
        preset = integer("controller preset", preset, 1, 3)
        if preset not in presets:
            raise ValueError(f"controller preset {preset} is not available yet (it is being computed)")
        if any(k in msg for k in ("rise_s", "fall_s", "hold_s")):
            raise ValueError("a stroke takes either a preset or rise_s/fall_s/hold_s, not both")
        rise, fall, hold = presets[preset]
    else:
        missing = [k for k in ("rise_s", "fall_s", "hold_s") if k not in msg]
        if missing:
            raise ValueError(f"a custom stroke needs {missing[0]} (or a preset 1, 2, 3)")
        rise = number("stroke rise time", msg["rise_s"], MIN_RAMP_S, MAX_PERIOD_S, "s")
        fall = number("stroke fall time", msg["fall_s"], MIN_RAMP_S, MAX_PERIOD_S, "s")
        hold = number("stroke hold time", msg["hold_s"], 0.0, MAX_PERIOD_S, "s")
    # The board takes whole milliseconds: check what will be sent, as the driver rounds it.
    if round(rise * 1000) < RISE_MIN_MS or round(fall * 1000) < RISE_MIN_MS:
        raise ValueError(f"stroke rise and fall times must be >= {RISE_MIN_MS} ms, got {rise:g} s and {fall:g} s")
    if round(rise * 1000) + round(fall * 1000) + 2 * round(hold * 1000) > PERIOD_MAX_MS:
        raise ValueError(f"stroke period rise + fall + 2 hold must be <= {MAX_PERIOD_S:g} s, "
                         f"got {rise + fall + 2 * hold:g} s")
    shape = msg.get("shape", "cosine")
    if shape not in SHAPES:
        raise ValueError(f"stroke shape must be one of {sorted(SHAPES)}, got {shape!r}")
    offset = number("stroke offset", msg.get("offset_deg", 0.0), -90.0, 90.0, "deg")
    direction = msg.get("direction", 1)
    if isinstance(direction, bool) or direction not in (1, -1):
        raise ValueError(f"stroke direction must be +1 or -1, got {direction!r}")
    from featherstar.stroke import Stroke

    return StrokeRequest(Stroke.from_deg(rise, fall, hold, amp, shape), offset, int(direction), preset)
