"""Helpers of the console tests."""

from __future__ import annotations

import time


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
