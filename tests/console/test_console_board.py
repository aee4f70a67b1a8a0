"""The console's session on the firmware in simavr (marked hil) and on the twin, checked at the
pins: a stroke moves the servo pulses, ARM -> FIRE 2:4 pulses that slot's solenoid for the
commanded time, the page leaving lets the watchdog send the servos to neutral."""

from __future__ import annotations

import pytest
from console_helpers import PULSE_TOL_US, SOLENOID_2_4, feed, wait_for
from device_boards import F_CPU, TwinBoard

from featherstar.console.recorder import Recorder
from featherstar.console.session import ConsoleSession
from featherstar.device.config import SafetyConfig


@pytest.fixture(params=[pytest.param("simavr", marks=pytest.mark.hil), "twin"])
def board(request, tmp_path):
    if request.param == "simavr":
        yield request.getfixturevalue("simavr_board")
        return
    b = TwinBoard(tmp_path / "pins.txt")
    yield b
    b.close()


def test_console_at_the_pins(board, tmp_path):
    s = ConsoleSession(board.url, recorder=Recorder(tmp_path / "s.jsonl"), safety=SafetyConfig(watchdog_ms=400))
    s.open()
    try:
        s.connect("page")
        assert s.command("page", {"type": "set_stroke", "layer": 1, "preset": 1})["ok"]
        assert s.command("page", {"type": "start", "layers": [1]})["ok"]
        feed(s, "page", 0.8)
        widths = {round(w / F_CPU * 1e6) for _, w in board.log().pulses("B1")}
        assert max(widths) > 1800 and min(widths) <= 1500  # the stroke moves the servo (40 deg = 400 us)
        r = s.command("page", {"type": "arm", "layer": 2, "slot": 4})
        f = s.command("page", {"type": "fire", "layer": 2, "slot": 4, "confirm_code": r["confirm_code"],
                               "pulse_ms": 150})
        assert f["ok"] and f["pulse_ms"] == 150
        feed(s, "page", 0.4)
        pulses = board.log().pulses(SOLENOID_2_4)
        assert len(pulses) == 1
        assert abs(pulses[0][1] / F_CPU * 1e6 - 150_000) < PULSE_TOL_US
        assert s.snapshot("page")["slots"][1][3]["state"] == "detached"
        s.disconnect("page")
        wait_for(lambda: not s.status.running, timeout=3.0)
        wait_for(lambda: all(abs(w / F_CPU * 1e6 - 1500) < 1 for _, w in board.log().pulses("B1")[-3:]), timeout=1.0)
        assert s.status.watchdog_tripped
    finally:
        s.close()
