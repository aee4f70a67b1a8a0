"""The twin's pin levels and the pin log the simavr harness writes too (hil/harness.c).

Lines: ``E cycle pin level`` (an edge), ``H cycle n value`` (HX711 conversion n), ``U cycle byte``
(a byte reaching the board), in cycles of the 16 MHz clock.
"""

from __future__ import annotations

from typing import TextIO

F_CPU = 16_000_000
#: Pin names (port + bit) of the firmware's pin map (firmware/featherstar/config.h).
SERVO_PINS = ("B1", "B2")
SOLENOID_PINS = ("D2", "D3", "D4", "D5", "D6", "D7", "B0", "B3", "B4", "C0", "C1", "C2")


def cycle(t: float) -> int:
    """CPU cycle of board time ``t`` [s]."""
    return int(round(t * F_CPU))


class PinLog:
    """Pin levels (all low at boot); writes to ``file`` when one is given."""

    def __init__(self, file: TextIO | None = None) -> None:
        self.file = file
        self._levels: dict[str, int] = {}

    def set(self, name: str, level: int, t: float) -> None:
        """Pin ``name`` to ``level`` at time ``t`` [s]; logged only when it changes."""
        if self._levels.get(name, 0) == level:
            return
        self._levels[name] = level
        if self.file:
            self.file.write(f"E {cycle(t)} {name} {level}\n")

    def uart(self, t: float, data: bytes) -> None:
        """Host bytes arriving at time ``t`` [s]."""
        if self.file:
            self.file.write("".join(f"U {cycle(t)} {b}\n" for b in data))

    def hx711(self, t: float, n: int, value: int) -> None:
        """HX711 conversion ``n`` read at time ``t`` [s], ``value`` [counts]."""
        if self.file:
            self.file.write(f"H {cycle(t)} {n} {value}\n")

    def flush(self) -> None:
        if self.file:
            self.file.flush()
