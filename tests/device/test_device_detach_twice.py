"""A second detach of a detached slot, on both backends: the firmware in simavr and the twin
answer ARM with STATE (PROTOCOL.md, "Detach"), the driver says "already detached", and the
solenoid pulses once."""

from __future__ import annotations

import time

import pytest

from featherstar.device import BadState, Device


def test_second_detach_of_a_slot_is_already_detached(board_factory):
    board = board_factory()
    with Device(board.url) as d:
        assert d.detach(1, 3, pulse_ms=50) == 50
        with pytest.raises(BadState, match="ARM: slot 1:3 is already detached") as err:
            d.detach(1, 3, pulse_ms=50)
        assert err.value.detail == 0                     # STATE's detail for ARM (PROTOCOL.md)
        time.sleep(0.1)
        st = d.status()
    assert st.detached == ((1, 3),)
    fired = [p for p in board.log().pulses("D4")]        # layer 1 slot 3 = solenoid 2 = D4
    assert len(fired) == 1
