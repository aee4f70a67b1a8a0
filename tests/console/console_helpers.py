"""Helpers of the console tests."""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "device"))  # the device tests' boards
from device_boards import F_CPU  # noqa: E402

#: Layer 2 slot 4 is solenoid (2 - 1) * 6 + (4 - 1) = 9: pin PC0 (docs/hardware.md).
SOLENOID_2_3 = "B4"
SOLENOID_2_4 = "C0"
#: Layer 1 slot 3 is solenoid 2: pin PD4.
SOLENOID_1_3 = "D4"
#: Detach pulses come 2.5-3 us long in simavr (the Timer2 interrupt's entry), up to 30 us behind a
#: servo edge's busy-wait (docs/hardware.md): the tolerance.
PULSE_TOL_US = 30


def us(cycles: int) -> float:
    """Board cycles (16 MHz) in microseconds."""
    return cycles / F_CPU * 1e6


def wait_for(cond, timeout: float = 5.0, step: float = 0.01):
    """Poll ``cond()`` until true; returns the seconds it took (AssertionError after timeout)."""
    t0 = time.monotonic()
    while not cond():
        if time.monotonic() - t0 > timeout:
            raise AssertionError(f"condition not met within {timeout} s")
        time.sleep(step)
    return time.monotonic() - t0


def feed(session, client: str, seconds: float) -> None:
    """Be a page that sends heartbeats every 0.1 s for ``seconds``."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        session.page_heartbeat(client)
        time.sleep(0.1)
