"""The rig twin's virtual clock (``sim://?clock=virtual``, issue 19): board time advances with the
board's own work while the host waits on the port, not with the host's wall clock.

Known truths: the HX711 converts every 12.5 ms of board time, so consecutive samples are exactly
that far apart; a seeded run is a pure function of its seed, so two runs (one of them with the
host stalling between requests, as a loaded machine does) give the same samples bit for bit; and
a stall of the host costs no board time, so the 1 s watchdog cannot fire from it.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from featherstar.device import Device
from featherstar.device.twin.options import SimOptionError, parse_url
from featherstar.rig import measure
from featherstar.stroke import Stroke

URL = "sim://?rig=1&seed=5&clock=virtual&eeprom=off"
STROKE = Stroke(0.1, 0.2, 0.0)


def _run(stall_s: float = 0.0):
    with Device(URL) as dev:
        if stall_s:
            real_heartbeat = dev.heartbeat

            def slow_heartbeat():
                time.sleep(stall_s)  # the host is busy; on a wall clock the board would run on
                return real_heartbeat()

            dev.heartbeat = slow_heartbeat  # type: ignore[method-assign]
        return measure(dev, STROKE, cycles=2, repeats=2, tare_samples=8), dev.now()


def test_two_runs_give_the_same_samples_even_with_a_stalling_host():
    a, end_a = _run()
    b, end_b = _run(stall_s=0.05)
    for name in ("raw_time", "raw_counts", "cycle_thrust", "tare_counts"):
        np.testing.assert_array_equal(a[name].values, b[name].values)
    assert end_a == end_b


def test_samples_are_one_conversion_period_apart_in_board_time():
    ds, _ = _run()
    t = ds.raw_time.values[ds.raw_repeat.values == 1]
    assert np.allclose(np.diff(t), 1 / 80, atol=1e-6)


def test_a_host_stall_longer_than_the_watchdog_costs_no_board_time():
    with Device(URL) as dev:
        dev.set_stroke(1, STROKE)
        dev.start([1])
        before = dev.now()
        time.sleep(1.2)  # longer than the board's 1 s watchdog, in wall time
        assert dev.now() == before
        dev.heartbeat()
        status = dev.status()
        assert status.running and not status.watchdog_tripped and status.watchdog_trips == 0
        dev.stop()


def test_clock_option_is_checked():
    assert parse_url("sim://?clock=virtual").clock == "virtual"
    assert parse_url("sim://").clock == "real"
    with pytest.raises(SimOptionError, match="clock must be one of real, virtual, got 'fast'"):
        parse_url("sim://?clock=fast")
    with pytest.raises(SimOptionError, match="speed .* applies to clock=real only"):
        parse_url("sim://?clock=virtual&speed=3")
