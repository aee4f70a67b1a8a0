"""The twin against the firmware, frame for frame: each scenario of differential_scenarios.py is
sent to the firmware in simavr and to the sim:// twin on one time base (differential.py says how,
and what is compared with which tolerance); any difference fails the test and is listed.

The three differences an outside client reported (issue: twin and firmware side by side) each
have their scenario: STOP's pulse in STATUS (stop_phases), the arm window after bad frames
(framing_around_arm), the bad-CRC heartbeats (bad_crc_heartbeats). On one time base none of them
differs; the last test shows that the comparison does see a twin that answers STOP otherwise.
"""

from __future__ import annotations

import functools

import pytest

import differential as D
from differential_scenarios import SCENARIOS
from featherstar.device.twin.board import TwinBoard

pytestmark = pytest.mark.hil


@functools.lru_cache(maxsize=None)
def firmware_trace(name: str) -> D.Trace:
    return D.run_firmware(SCENARIOS[name]())


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_twin_answers_as_the_firmware(firmware_build, name):
    script = SCENARIOS[name]()
    fw, tw = firmware_trace(name), D.run_twin(script)
    assert fw.messages, "the firmware sent nothing"
    diffs = D.differences(script, fw, tw)
    assert not diffs, f"{name}: {len(diffs)} differences:\n" + "\n".join(diffs)


def test_the_comparison_sees_a_twin_that_stops_its_pulse_at_once(firmware_build, monkeypatch):
    """The issue's first case read the other way (the neutral pulse in the frame under way, not
    from the next frame) is a difference the test reports, in STATUS pulse_us right after STOP."""
    stop_layers = TwinBoard.stop_layers

    def stop_at_once(self, mask):
        stop_layers(self, mask)
        self._current_ticks = list(self.next_ticks)

    monkeypatch.setattr(TwinBoard, "stop_layers", stop_at_once)
    script = SCENARIOS["stop_phases"]()
    diffs = D.differences(script, firmware_trace("stop_phases"), D.run_twin(script))
    assert any("right after STOP" in d and "STATUS" in d for d in diffs), diffs
