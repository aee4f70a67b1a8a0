"""The rig twin under load: a slow feather simulation (a cold numba cache: 1-2 s of import and
compile, longer on a loaded machine) and both cores busy in other processes must not make the
twin's watchdog trip (it did in 3 of 7 loaded runs and on every cold start); when the watchdog
does trip, the error names it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from featherstar.device import Device, DeviceError
from featherstar.device.twin.board import TWIN_BUDGET_S
from featherstar.device.twin.thrust import FeatherThrust
from featherstar.rig import measure
from featherstar.stroke import Stroke

STROKE = Stroke.from_deg(0.1, 0.2, 0.0)   # period 0.3 s
#: Extra time the feather simulation takes here: above the 1 s watchdog with margin, as a cold
#: numba cache on a loaded 2-core machine gives.
SLOW_SIMULATION_S = 1.5


@pytest.fixture
def slow_simulation(monkeypatch):
    original = FeatherThrust._last_cycle

    def slow(self, s):
        time.sleep(SLOW_SIMULATION_S)
        return original(self, s)

    monkeypatch.setattr(FeatherThrust, "_last_cycle", slow)


@pytest.fixture
def loaded_cores():
    """Two other processes spinning, one per core of the CI machine; stopped by the test."""
    procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    yield procs
    for p in procs:
        p.kill()
        p.wait(10)


def test_rig_measurement_holds_under_load_with_a_slow_simulation(slow_simulation, loaded_cores):
    with Device("sim://?rig=1&seed=4&noise_n=0") as d:
        ds = measure(d, STROKE, cycles=3, repeats=2)
        off_clock = d.port.board.off_clock_s
        trips = d.status().watchdog_trips
    assert all(p.poll() is None for p in loaded_cores)          # the load ran all along
    assert trips == 0
    assert off_clock >= SLOW_SIMULATION_S - TWIN_BUDGET_S         # the simulation was kept off the clock
    assert list(ds.samples.values) == [72, 72]                   # 80/s x 0.9 s per repeat, as unloaded
    assert np.all(np.isfinite(ds.cycle_thrust.values))


def test_a_tripped_watchdog_is_named(monkeypatch):
    # The host falls silent for 1.3 s once the stroke runs (a stalled link): the board stops the
    # stroke (EVENT WATCHDOG) and measure says so, instead of "no samples past cycle N".
    calls = {"n": 0}
    original = Device.keepalive

    def stalling(self, duration, *a, **k):
        calls["n"] += 1
        if calls["n"] == 2:                                        # the first keepalive after START
            time.sleep(1.3)
        return original(self, duration, *a, **k)

    monkeypatch.setattr(Device, "keepalive", stalling)
    with Device("sim://?rig=1&noise_n=0") as d:
        with pytest.raises(DeviceError, match="watchdog stopped the stroke in repeat 1 .board event WATCHDOG"):
            measure(d, STROKE, cycles=3, repeats=1)


@pytest.mark.slow
def test_cli_rig_measure_on_a_cold_numba_cache_under_load(tmp_path, loaded_cores):
    # The reported failure end to end: `featherstar rig measure --port sim://?rig=1` as the first
    # run after install (an empty numba cache: the feather kernels compile inside the twin, 10-30 s
    # here) with both cores busy. Before the fix it failed every time (board event WATCHDOG).
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba-cache"))
    r = subprocess.run([sys.executable, "-m", "featherstar", "rig", "measure", "--port", "sim://?rig=1",
                        "--rise", "0.1", "--fall", "0.2", "--hold", "0", "--cycles", "2", "--repeats", "1",
                        "--out", str(tmp_path / "rig"), "--json"], capture_output=True, text=True, env=env,
                       timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "WATCHDOG" not in r.stderr
    assert json.loads(r.stdout)["samples"] == [48]             # 80/s x 0.6 s
