"""The emergency stop and the per-layer STOP, at the pins, on both backends (the firmware in
simavr and the sim:// twin): ESTOP cuts a solenoid pulse under way within 1 ms of the frame's
arrival, the servos are at neutral from the next frame, and START, ARM and FIRE are refused until
CLEAR; STOP_LAYERS stops one layer while the other runs on, and START lets it join again at the
running stroke time."""

from __future__ import annotations

import numpy as np
import pytest

from device_boards import F_CPU
from featherstar.device import Device, SafetyConfig
from featherstar.device import codec
from featherstar.device import protocol as P
from featherstar.device.errors import EmergencyStopped, OutOfRange
from featherstar.device.limits import CLEAR_MAGIC, SERVO_FRAME_US
from featherstar.stroke import Stroke, stroke_angle
from test_device_board import PULSE_TOL_US, drain, raw_exchange, solenoid_pulses, wait_board_ms

US = F_CPU // 1_000_000
FRAME = SERVO_FRAME_US * US
#: The issue's bound: the pulse ends within 1 ms of the ESTOP frame's arrival.
ESTOP_LATENCY_US = 1000.0


def frame_end(board, log, wire: bytes) -> int:
    """Cycle at which the board had the whole of (the last occurrence of) ``wire``: the pin log
    stamps bytes when they reach the UART, which takes them one character time each, in order."""
    free, done = 0, []
    for cycle, _ in log.uart_rx:
        free = max(cycle, free) + board.rx_char_cycles
        done.append(free)
    data = bytes(b for _, b in log.uart_rx)
    i = data.rfind(wire)
    assert i >= 0, f"{wire.hex()} never reached the board"
    return done[i + len(wire) - 1]


def sent_wire(d: Device, cmd: P.Cmd, body: bytes = b"") -> bytes:
    """The wire bytes of the request the driver just sent (its seq is the driver's last)."""
    return codec.encode(bytes([d._seq, cmd]) + body)


def test_estop_cuts_a_pulse_under_way_and_latches_until_clear(board_factory):
    board = board_factory()
    with Device(board.url) as d:
        try:
            d.set_safety(SafetyConfig(cooldown_ms=100))
            d.set_stroke(1, Stroke.from_deg(0.1, 0.2, 0.0, 30.0))
            d.start([1])
            wait_board_ms(d, 200)
            token, _ = d.arm(1, 6)
            d.fire(1, 6, token, pulse_ms=500)
            wait_board_ms(d, 100)                      # 100 ms into the 500 ms pulse
            assert d.status().solenoid_on
            d.estop()
            estop_wire = sent_wire(d, P.Cmd.ESTOP)
            st = d.status()
            assert st.estop and not st.running and not st.armed and not st.solenoid_on
            # Latched: START, ARM and FIRE refused with the named status, also in a new session.
            with pytest.raises(EmergencyStopped, match="emergency stop is latched"):
                d.start([1])
            with pytest.raises(EmergencyStopped):
                d.arm(1, 5)
            with pytest.raises(EmergencyStopped):
                d.fire(1, 5, token)
            d.stop()                                   # stopping is always allowed
            d._handshake(5.0)
            assert d.status().estop
            with pytest.raises(EmergencyStopped):
                d.arm(1, 5)
            with pytest.raises(OutOfRange):            # a stray CLEAR without the magic number
                d._transact(P.Cmd.CLEAR, (CLEAR_MAGIC ^ 1,))
            assert d.status().estop
            wait_board_ms(d, 150)                      # past the cut pulse's cool-down
        finally:
            d.clear_estop()
        assert not d.status().estop
        assert d.detach(1, 5, pulse_ms=20) == 20       # cleared: the board detaches again
        wait_board_ms(d, 60)
        d.refit([(1, 5), (1, 6)])
    log = board.log()
    fired = solenoid_pulses(log)
    assert fired.keys() == {"D6", "D7"}, fired        # layer 1 slots 5 and 6, nothing else
    (rise, width), = fired["D7"]
    cut = rise + width
    arrived = frame_end(board, log, estop_wire)
    latency_us = (cut - arrived) / US
    assert 0 <= latency_us <= ESTOP_LATENCY_US, latency_us
    assert 90_000 <= width / US <= 200_000            # it was cut, not ended by its 500 ms timer
    pulses = [(r, w / US) for r, w in log.pulses("B1")]
    before = [w for r, w in pulses if r < cut]
    after = [w for r, w in pulses if cut < r < cut + 10 * FRAME]
    assert any(abs(w - 1500) > 5 for w in before)     # the stroke was moving ...
    assert len(after) >= 9 and all(abs(w - 1500) <= 1 for w in after), after   # ... neutral from the next frame
    print(f"[{board.kind}] ESTOP cut the 500 ms pulse after {width / US / 1000:.1f} ms, "
          f"{latency_us:.1f} us after the frame arrived; servo at 1500 us from the next frame")


@pytest.mark.parametrize("queued", [5, 40])
def test_estop_behind_a_burst_of_requests_still_cuts_at_once(board_factory, queued):
    """ESTOP written behind a burst of STATUS requests: their replies hold the firmware's loop
    while the transmit buffer drains (3 ms each), and 40 of them overflow its receive queue, but
    every byte taken in is sniffed for ESTOP, so the cut stays within 1 ms of its arrival."""
    board = board_factory()
    with Device(board.url) as d:
        try:
            d.set_safety(SafetyConfig(cooldown_ms=100))
            token, _ = d.arm(1, 6)
            d.fire(1, 6, token, pulse_ms=500)
            wait_board_ms(d, 50)
            burst = b"".join(codec.encode(P.request_data(100 + i, P.Cmd.STATUS)) for i in range(queued))
            estop = codec.encode(P.request_data(99, P.Cmd.ESTOP))
            if queued <= 5:
                msgs = raw_exchange(d, burst + estop)
                assert any(m.type == P.Cmd.ESTOP | P.REPLY_BIT and m.status == P.Status.OK for m in msgs)
            else:  # the firmware's queue overflows: later requests (the ESTOP's reply too) are lost
                d.port.write(burst + estop)
                drain(d, 1.5)
            assert d.status().estop
        finally:
            d.clear_estop()
    log = board.log()
    (rise, width), = log.pulses("D7")
    latency_us = (rise + width - frame_end(board, log, estop)) / US
    print(f"[{board.kind}] ESTOP behind {queued} STATUS requests: pulse cut {latency_us:.1f} us after it arrived")
    assert 0 <= latency_us <= ESTOP_LATENCY_US, latency_us


def test_estop_acts_without_a_session_and_answers_a_repeat(board_factory):
    board = board_factory()
    with Device(board.url) as d:
        try:
            assert not d.status().estop
            estop = codec.encode(P.request_data(77, P.Cmd.ESTOP))
            d.port.write(codec.encode(P.request_data(78, P.Cmd.HELLO, 99, 0)))   # a failed HELLO ends the session
            msgs = raw_exchange(d, estop + estop)                                  # and the same frame twice
            replies = [m for m in msgs if m.type == P.Cmd.ESTOP | P.REPLY_BIT]
            assert [m.status for m in replies] == [P.Status.OK, P.Status.OK], msgs
            d._handshake(5.0)
            assert d.status().estop          # set by the ESTOP sent without a session
        finally:
            d.clear_estop()
        assert not d.status().estop


def test_estop_on_a_board_older_than_protocol_1_1_still_stops_the_strokes(tmp_path):
    """A board of protocol 1.0 has no ESTOP: the driver sends it STOP (every stroke to neutral)
    instead of nothing (the twin stands in for it, its HELLO read as 1.0)."""
    import dataclasses

    with Device("sim://") as d:
        d.set_stroke(1, Stroke.from_deg(0.1, 0.2, 0.0, 30.0))
        d.start([1])
        assert d.status().running
        d.info = dataclasses.replace(d.info, protocol=(d.info.protocol[0], 0))
        d.estop()
        st = d.status()
        assert not st.running and not st.estop   # stopped, and no latch: the old board has none


def _layer_pulses(log, pin: str) -> tuple[np.ndarray, np.ndarray]:
    p = log.pulses(pin)
    return np.array([r for r, _ in p]), np.array([w for _, w in p]) / US


def test_stop_one_layer_keeps_the_other_running_and_start_joins_in_phase(board_factory):
    board = board_factory()
    s1 = Stroke.from_deg(0.1, 0.3, 0.05, 40.0, "cosine")   # period 0.5 s
    s2 = Stroke.from_deg(0.15, 0.2, 0.0, 30.0, "linear")   # period 0.35 s
    with Device(board.url) as d:
        d.set_stroke(1, s1)
        d.set_stroke(2, s2)
        d.start([1, 2])
        start_wire = sent_wire(d, P.Cmd.START, bytes([3]))
        wait_board_ms(d, 400)
        d.stop([2])
        stop_wire = sent_wire(d, P.Cmd.STOP_LAYERS, bytes([2]))
        st = d.status()
        assert st.running_layers == (1,) and st.time_ms >= 360
        wait_board_ms(d, 300)
        d.start([2])
        join_wire = sent_wire(d, P.Cmd.START, bytes([2]))
        st2 = d.status()
        assert st2.running_layers == (1, 2) and st2.time_ms >= st.time_ms + 280   # the stroke time ran on
        wait_board_ms(d, 400)
        d.stop()
        wait_board_ms(d, 60)
    log = board.log()
    r1, w1 = _layer_pulses(log, "B1")
    r2, w2 = _layer_pulses(log, "B2")
    n = min(len(w1), len(w2))
    r1, w1, r2, w2 = r1[:n], w1[:n], r2[:n], w2[:n]
    k0 = int(np.argmax(np.abs(w1 - 1500) > 2)) - 1       # stroke time 0 (layer 1 leaves neutral after it)
    assert r1[k0] > log.arrival(start_wire)
    end = int(np.nonzero(np.abs(w1 - 1500) > 2)[0][-1])  # the last moving frame before the final STOP
    k = np.arange(k0, end + 1)
    t = (k - k0) * SERVO_FRAME_US * 1e-6
    err1 = w1[k] - (1500 + 10.0 * np.degrees(stroke_angle(s1, t)))
    assert np.max(np.abs(err1)) <= PULSE_TOL_US, np.max(np.abs(err1))   # layer 1 never restarted
    exp2 = 1500 + 10.0 * np.degrees(stroke_angle(s2, t))
    stopped = frame_end(board, log, stop_wire) + FRAME
    joined = frame_end(board, log, join_wire) + FRAME
    run_a = r2[k] < frame_end(board, log, stop_wire)
    off = (r2[k] > stopped) & (r2[k] < frame_end(board, log, join_wire))
    run_b = r2[k] > joined
    assert run_a.sum() >= 15 and off.sum() >= 10 and run_b.sum() >= 15
    assert np.max(np.abs(w2[k][run_a] - exp2[run_a])) <= PULSE_TOL_US
    assert np.all(np.abs(w2[k][off] - 1500) <= 1)                        # stopped: neutral
    err_b = np.max(np.abs(w2[k][run_b] - exp2[run_b]))
    assert err_b <= PULSE_TOL_US, err_b                                  # joined at the shared stroke time
    print(f"[{board.kind}] layer 2 stopped for {off.sum()} frames and joined again in phase "
          f"(max error {err_b:.2f} us); layer 1 ran on (max error {np.max(np.abs(err1)):.2f} us)")


def test_start_of_a_running_layer_is_busy_and_estop_survives_a_reopen(tmp_path):
    from featherstar.device.errors import Busy

    url = f"sim://?eeprom={tmp_path / 'ee.json'}"
    with Device(url) as d:
        d.set_stroke(1, Stroke.from_deg(0.1, 0.2, 0.0, 30.0))
        d.start([1])
        with pytest.raises(Busy):
            d.start([1])
        d.estop()
    with Device(url) as d:              # a new run (a reset): the latch is in the EEPROM
        assert d.status().estop
        with pytest.raises(EmergencyStopped):
            d.arm(1, 1)
        d.clear_estop()
    with Device(url) as d:
        assert not d.status().estop


def test_device_estop_and_clear_commands(capsys, tmp_path):
    import json

    from featherstar.cli import main

    port = f"sim://?eeprom={tmp_path / 'ee.json'}"
    assert main(["device", "estop", "--port", port, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["estop"] and not out["solenoid_on"] and not out["running"]
    # latched in the board's EEPROM: a new connection is refused a START
    assert main(["device", "run", "--port", port, "--rise", "0.1", "--fall", "0.2", "--hold", "0",
                 "--duration", "0.2"]) != 0
    assert "emergency stop is latched" in capsys.readouterr().err
    assert main(["device", "clear", "--port", port, "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == {"port": port, "was_latched": True, "estop": False}
    assert main(["device", "clear", "--port", port, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["was_latched"] is False


def test_a_clear_queued_before_a_sniffed_estop_does_not_end_its_latch(board_factory):
    """A host that writes STATUS requests, a CLEAR and an ESTOP at once: the firmware acts on the
    ESTOP while the dispatcher is still answering the STATUS requests ahead of it, so the CLEAR
    that was sent before it must not end the latch (the firmware answers it ESTOP). The twin has no
    queue and takes them in order (CLEAR, then ESTOP); both end latched."""
    board = board_factory()
    with Device(board.url) as d:
        try:
            burst = b"".join(codec.encode(P.request_data(100 + i, P.Cmd.STATUS)) for i in range(5))
            clear = codec.encode(P.request_data(110, P.Cmd.CLEAR, CLEAR_MAGIC))
            estop = codec.encode(P.request_data(111, P.Cmd.ESTOP))
            msgs = raw_exchange(d, burst + clear + estop)
            (reply,) = [m for m in msgs if m.type == P.Cmd.CLEAR | P.REPLY_BIT]
            if board.kind == "simavr":
                assert reply.status == P.Status.ESTOP, msgs
            assert d.status().estop
        finally:
            d.clear_estop()
        assert not d.status().estop
