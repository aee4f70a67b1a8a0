"""A layer's stroke and servo as the board holds them, in its integer units, and the pulses they give.

Mirrors StrokeParams / ServoParams and their functions in firmware/featherstar/stroke.cpp.
"""

from __future__ import annotations

import dataclasses
import math

from featherstar.device import limits as L
from featherstar.stroke.profile import segment_angle_rate_acc


@dataclasses.dataclass
class BoardStroke:
    """SET_STROKE's fields: times [ms], amplitude and offset [0.01 deg], shape code, direction +-1."""

    rise_ms: int = 0
    fall_ms: int = 0
    hold_ms: int = 0
    amplitude_cdeg: int = 0
    shape: int = 0
    offset_cdeg: int = 0
    direction: int = 1
    valid: bool = False

    @property
    def period_ms(self) -> int:
        return self.rise_ms + self.fall_ms + 2 * self.hold_ms

    def angle_deg(self, t_ms: int) -> float:
        """Stroke angle [deg] at ``t_ms`` since the start; mirror of stroke_angle_deg."""
        period = self.period_ms
        if period == 0:
            return 0.0
        # The segment is found in whole milliseconds, as the firmware does; the ramp itself is the
        # Python stroke's (featherstar.stroke), so twin, firmware and simulator share one definition.
        tau = t_ms % period
        for seg, length in enumerate((self.rise_ms, self.hold_ms, self.fall_ms, self.hold_ms)):
            if tau < length or seg == 3:
                break
            tau -= length
        return segment_angle_rate_acc(seg, tau / 1000.0, self.rise_ms / 1000.0, self.fall_ms / 1000.0,
                                      self.amplitude_cdeg * 0.01, self.shape)[0]


@dataclasses.dataclass
class BoardServo:
    """SET_SERVO's fields: pulse range, centre, trim [us] and scale [0.01 us/deg]."""

    min_us: int = L.SERVO_MIN_US
    max_us: int = L.SERVO_MAX_US
    center_us: int = L.SERVO_CENTER_US
    trim_us: int = L.SERVO_TRIM_US
    scale: int = L.SERVO_SCALE_CUS_PER_DEG

    def us_unclamped(self, s: BoardStroke, angle_deg: float) -> float:
        """Pulse [us] for stroke angle ``angle_deg`` before clamping (servo_us_unclamped)."""
        return self.center_us + self.trim_us + s.direction * (s.offset_cdeg * 0.01 + angle_deg) * self.scale * 0.01

    def ticks(self, s: BoardStroke, angle_deg: float) -> int:
        """Pulse [ticks of 1 / TICKS_PER_US us], clamped to [min, max] (servo_ticks_for)."""
        us = min(max(self.us_unclamped(s, angle_deg), self.min_us), self.max_us)
        return int(math.floor(us * L.TICKS_PER_US + 0.5))

    def neutral_ticks(self) -> int:
        """Pulse of centre + trim [ticks], clamped (servo_neutral_ticks)."""
        return L.TICKS_PER_US * min(max(self.center_us + self.trim_us, self.min_us), self.max_us)

    def in_range(self, s: BoardStroke) -> bool:
        """Whether the pulses at angle 0 and at the amplitude lie within [min, max] (pulses_in_range)."""
        lo, hi = sorted((self.us_unclamped(s, 0.0), self.us_unclamped(s, s.amplitude_cdeg * 0.01)))
        return lo >= self.min_us - 0.01 and hi <= self.max_us + 0.01
