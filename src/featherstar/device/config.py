"""Board settings sent over the wire: servo calibration and detach/safety limits.

Validated when built (pyserial's habit), converted to the protocol's integer units by the
driver. Defaults and limits are the firmware's (featherstar.device.limits, from
firmware/protocol_limits.toml).
"""

from __future__ import annotations

import dataclasses

from featherstar.device import limits as L
from featherstar.errors import require_in_range

#: Units of the wire's servo scale per us/deg (the scale is sent in 0.01 us per degree).
_CUS_PER_US = 100


@dataclasses.dataclass(frozen=True)
class ServoConfig:
    """One layer's servo: pulse range, centre, trim [us] and scale [us/deg]."""

    min_us: int = L.SERVO_MIN_US
    max_us: int = L.SERVO_MAX_US
    center_us: int = L.SERVO_CENTER_US
    trim_us: int = L.SERVO_TRIM_US
    us_per_deg: float = L.SERVO_SCALE_CUS_PER_DEG / _CUS_PER_US

    def __post_init__(self) -> None:
        require_in_range("servo min pulse", self.min_us, L.SERVO_LIMIT_MIN_US, L.SERVO_LIMIT_MAX_US, "us")
        require_in_range("servo max pulse", self.max_us, L.SERVO_LIMIT_MIN_US, L.SERVO_LIMIT_MAX_US, "us")
        if self.min_us >= self.max_us:
            raise ValueError(f"servo min pulse must be < max pulse, got {self.min_us} >= {self.max_us} us")
        require_in_range("servo trim", self.trim_us, -L.SERVO_LIMIT_TRIM_US, L.SERVO_LIMIT_TRIM_US, "us")
        require_in_range("servo neutral pulse (centre + trim)", self.center_us + self.trim_us,
                         self.min_us, self.max_us, "us")
        require_in_range("servo scale", self.us_per_deg, L.SERVO_SCALE_MIN_CUS_PER_DEG / _CUS_PER_US,
                         L.SERVO_SCALE_MAX_CUS_PER_DEG / _CUS_PER_US, "us/deg")

    @property
    def neutral_us(self) -> int:
        return int(self.center_us + self.trim_us)

    def wire(self) -> tuple[int, int, int, int, int]:
        return (int(self.min_us), int(self.max_us), int(self.center_us), int(self.trim_us),
                int(round(self.us_per_deg * _CUS_PER_US)))


@dataclasses.dataclass(frozen=True)
class SafetyConfig:
    """Detach pulse default and maximum [ms] (hard maximum ``PULSE_HARD_MAX_MS``), cool-down after
    a pulse [ms], arm-to-fire window [ms], host-silence watchdog [ms]."""

    default_pulse_ms: int = L.PULSE_DEFAULT_MS
    max_pulse_ms: int = L.PULSE_HARD_MAX_MS
    cooldown_ms: int = L.COOLDOWN_MS
    arm_window_ms: int = L.ARM_WINDOW_MS
    watchdog_ms: int = L.WATCHDOG_MS

    def __post_init__(self) -> None:
        require_in_range("detach max pulse", self.max_pulse_ms, 1, L.PULSE_HARD_MAX_MS, "ms")
        require_in_range("detach default pulse", self.default_pulse_ms, 1, self.max_pulse_ms, "ms")
        require_in_range("detach cool-down", self.cooldown_ms, 0, L.COOLDOWN_MAX_MS, "ms")
        require_in_range("arm window", self.arm_window_ms, L.ARM_WINDOW_MIN_MS, L.ARM_WINDOW_MAX_MS, "ms")
        require_in_range("watchdog timeout", self.watchdog_ms, L.WATCHDOG_MIN_MS, L.WATCHDOG_MAX_MS, "ms")

    def wire(self) -> tuple[int, int, int, int, int]:
        return (int(self.default_pulse_ms), int(self.max_pulse_ms), int(self.cooldown_ms),
                int(self.arm_window_ms), int(self.watchdog_ms))
