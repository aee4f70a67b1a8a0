"""The board, end to end through the host driver, on both backends: the firmware running in
simavr (hil) and the sim:// twin. Pin-level claims are checked on the pin log (cycle times).

Tolerances: pulse widths within 10 us of the commanded profile and set-points within 1 % of
the amplitude (issue 6); detach pulses within DETACH_TOL_US of the commanded length (see there).
"""

from __future__ import annotations

import json
import math
import random
import struct
import time

import numpy as np
import pytest

from device_boards import F_CPU, PinLog
from featherstar.device import limits as L
from featherstar.device import (BadState, Busy, Device, NotArmed, OutOfRange, SafetyConfig, Unsupported)
from featherstar.device import codec
from featherstar.device import protocol as P
from featherstar.device.errors import BadLength, NoSession, UnknownCommand, VersionMismatch
from featherstar.device.limits import PROTO_MAJOR, PROTO_MINOR, SERVO_FRAME_US
from featherstar.device.twin.commands import FIRMWARE_VERSION
from featherstar.device.twin.loadcell import hx711_pattern
from featherstar.device.twin.pinlog import SOLENOID_PINS
from featherstar.stroke import Stroke, stroke_angle

US = F_CPU // 1_000_000          # cycles per microsecond
FRAME = SERVO_FRAME_US * US          # cycles per servo frame
PULSE_TOL_US = 10.0              # issue 6: pulse widths within 10 us
SETPOINT_TOL = 0.01              # issue 6: set-points within 1 % of the amplitude
# The 1 kHz Timer2 tick switches a detach pulse off. It has the highest priority of the board's
# interrupts but waits for one already running: the longest is a servo edge (Timer1 COMPB enters
# 16 us early and busy-waits for the exact tick), about 20 us with entry and exit; its own entry
# adds about 3 us. A solenoid needs milliseconds, so this is far inside what matters.
DETACH_TOL_US = 30.0
# Host silence allowed in the watchdog test: below the 500 ms pulse it must cut, far above the
# 20 ms between heartbeats (a margin for a busy test machine).
WATCHDOG_TEST_MS = 400
# Main-loop latency between the board having a whole request and acting on it.
LOOP_LATENCY_US = 1000.0
#: Pins that are not solenoid gates: servos, LED (B5), HX711 (C3 DOUT, C4 SCK).
NOT_SOLENOIDS = {"B1", "B2", "B5", "C3", "C4"}
SAMPLE_JITTER_US = 1000.0         # main-loop latency in stamping a load-cell sample
# Latency of the frame-start interrupt (Timer1 COMPA) behind another one already running (Timer0,
# the UART): up to 8.9 us measured over 6000 frames in simavr with heartbeats streaming, 15 us
# for margin; it moves a rising edge, never a width (each fall is timed from its own rise).
FRAME_JITTER_US = 15.0


def wait_board_ms(d: Device, ms: int) -> None:
    """Keep the link alive until the board's own clock has advanced by ``ms``."""
    t0 = d.heartbeat()
    while d.heartbeat() - t0 < ms:
        time.sleep(0.02)


def raw_exchange(d: Device, wire: bytes) -> list[P.Reply]:
    """Write raw bytes followed by a HEARTBEAT; return every message that came before its reply.
    The board handles its input in order, so that is all the raw bytes caused, however slowly a
    busy machine runs the simulation (no fixed wait)."""
    seq = d._next_seq()
    d.port.write(wire + codec.encode(P.request_data(seq, P.Cmd.HEARTBEAT)))
    out: list[P.Reply] = []
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:
        for m in d._poll(0.05):
            if m.seq == seq and m.type == P.Cmd.HEARTBEAT | P.REPLY_BIT:
                return out
            out.append(m)
    raise AssertionError(f"no reply to the HEARTBEAT (seq {seq}) after {wire.hex()}; got {out}")


def drain(d: Device, wait: float) -> list[P.Reply]:
    out: list[P.Reply] = []
    end = time.monotonic() + wait
    while time.monotonic() < end:
        out += d._poll(0.02)
    return out


def test_handshake(board_factory):
    board = board_factory()
    d = Device(board.url)
    d._open_port()
    with pytest.raises(NoSession, match="HELLO first"):  # nothing but HELLO before a session
        d._transact(P.Cmd.STATUS, reconnect=False)
    with pytest.raises(VersionMismatch):
        d._transact(P.Cmd.HELLO, (PROTO_MAJOR + 1, 0))
    info = d._handshake(5.0)
    assert info.protocol == (PROTO_MAJOR, PROTO_MINOR)
    assert (info.n_layers, info.n_slots, info.frame_us, info.pulse_hard_max_ms) == (2, 6, 20000, 500)
    assert info.rig is False
    assert info.firmware == FIRMWARE_VERSION     # the twin mirrors this firmware release
    st = d.status()
    assert not st.running and st.detached == () and [ls.pulse_us for ls in st.layers] == [1500, 1500]
    d.close()


def test_stroke_pulses_match_python_profile(board_factory):
    board = board_factory()
    s1 = Stroke.from_deg(0.1, 0.3, 0.05, 40.0, "cosine")   # period 0.5 s
    s2 = Stroke.from_deg(0.15, 0.2, 0.0, 30.0, "linear")   # period 0.35 s
    with Device(board.url) as d:
        d.set_stroke(1, s1)
        d.set_stroke(2, s2, offset_deg=5.0, direction=-1)
        d.start([1, 2])
        start_wire = codec.encode(bytes([d._seq, P.Cmd.START, 3]))
        wait_board_ms(d, 300)
        # Detaching mid-run (the source's way to steer) must not disturb the strokes: FIRE's
        # EEPROM write holds the main loop for milliseconds, the solenoid shares PORTB's tick.
        assert d.detach(1, 2, pulse_ms=100) == 100
        wait_board_ms(d, 500)
        st = d.status()
        d.stop()
        wait_board_ms(d, 60)
    assert st.running and st.running_layers == (1, 2)
    # The board's own set-points (STATUS: the frame under way) against the Python stroke.
    t_st = st.time_ms / 1000
    assert abs(st.layers[0].angle_deg - math.degrees(stroke_angle(s1, t_st))) <= SETPOINT_TOL * 40.0 + 0.005
    assert abs(st.layers[1].angle_deg - math.degrees(stroke_angle(s2, t_st))) <= SETPOINT_TOL * 30.0 + 0.005
    log = board.log()
    p1, p2 = log.pulses("B1"), log.pulses("B2")
    rises = np.array([r for r, _ in p1])
    # Hardware-timed frames (Timer1 CTC): 20 ms apart on average to the cycle; each rising edge
    # may be held up by another interrupt by a few us (FRAME_JITTER_US), the mean only by the
    # jitter of the two end points.
    assert abs((rises[-1] - rises[0]) / (len(rises) - 1) - FRAME) <= 2 * FRAME_JITTER_US * US / (len(rises) - 1)
    assert np.all(np.abs(np.diff(rises) - FRAME) <= FRAME_JITTER_US * US)
    # Layer 2's pulse follows layer 1's in every frame.
    n = min(len(p1), len(p2))
    assert all(abs(p2[i][0] - (p1[i][0] + p1[i][1])) <= 2 * US for i in range(n))
    w1 = np.array([w for _, w in p1[:n]]) / US
    w2 = np.array([w for _, w in p2[:n]]) / US
    # Stroke time 0 is the frame before layer 1 first leaves neutral (its angle at t = 0 is 0).
    k0 = int(np.argmax(np.abs(w1 - 1500) > 2)) - 1
    # ... which begins within one 20 ms frame of the board having received the whole START frame
    # (its bytes enter the receiver together and take one character time each), plus the main
    # loop's latency.
    delay = p1[k0][0] - log.arrival(start_wire)
    received = len(start_wire) * board.rx_char_cycles
    assert received < delay <= received + FRAME + LOOP_LATENCY_US * US, (delay / US, received / US)
    frames = st.time_ms // 20
    k = np.arange(k0, k0 + frames)
    t = (k - k0) * 0.02
    exp1 = 1500 + 10.0 * np.degrees(stroke_angle(s1, t))
    exp2 = 1500 - 10.0 * (5.0 + np.degrees(stroke_angle(s2, t)))
    err1, err2 = w1[k] - exp1, w2[k] - exp2
    assert np.max(np.abs(err1)) <= PULSE_TOL_US, np.max(np.abs(err1))
    assert np.max(np.abs(err2)) <= PULSE_TOL_US, np.max(np.abs(err2))
    # Set-points as angles (10 us/deg, the default scale) against the Python stroke.
    assert np.max(np.abs(err1 / 10.0)) <= SETPOINT_TOL * 40.0
    assert np.max(np.abs(err2 / 10.0)) <= SETPOINT_TOL * 30.0
    # Before the start and after the stop: neutral.
    assert np.all(np.abs(w1[:k0] - 1500) <= 1) and np.all(np.abs(w1[-2:] - 1500) <= 1)
    # The mid-run detach: layer 1 slot 2 = D3, one pulse of 100 ms, nothing else.
    fired = solenoid_pulses(log)
    assert fired.keys() == {"D3"} and len(fired["D3"]) == 1
    assert abs(fired["D3"][0][1] / US - 100_000) <= DETACH_TOL_US
    assert p1[k0][0] < fired["D3"][0][0] < p1[k0 + frames - 1][0]
    print(f"[{board.kind}] max pulse error layer 1 {np.max(np.abs(err1)):.2f} us, "
          f"layer 2 {np.max(np.abs(err2)):.2f} us over {frames} frames; set-point error "
          f"{np.max(np.abs(err1 / 10.0)) / 40.0 * 100:.2f} % / {np.max(np.abs(err2 / 10.0)) / 30.0 * 100:.2f} % of A; "
          f"stroke began {delay / US / 1000:.2f} ms after START arrived")


def test_detach_needs_arming_and_pulses_one_pin(board_factory):
    board = board_factory()
    with Device(board.url) as d:
        d.set_safety(SafetyConfig(cooldown_ms=1000))
        with pytest.raises(NotArmed):
            d.fire(1, 2, token=1234)
        token, window = d.arm(2, 4)
        assert window == 2000
        with pytest.raises(NotArmed):
            d.fire(2, 4, token ^ 1)          # wrong token
        with pytest.raises(NotArmed):
            d.fire(2, 4, token)              # that attempt used up the arming
        token, _ = d.arm(2, 5)
        with pytest.raises(NotArmed):
            d.fire(2, 4, token)              # armed another slot
        wait_board_ms(d, 40)
        assert not solenoid_pulses(board.log()), "a solenoid fired without arming"
        token, _ = d.arm(2, 4)
        assert d.fire(2, 4, token, pulse_ms=120) == 120
        with pytest.raises(Busy):
            d.detach(1, 1)                   # a pulse is on
        wait_board_ms(d, 120 + 100)
        with pytest.raises(Busy):
            d.detach(1, 1)                   # cooling down (1 s after the pulse)
        wait_board_ms(d, 1000)
        assert d.detach(1, 1) == 200         # default pulse
        wait_board_ms(d, 250)
        st = d.status()
        assert st.detached == ((1, 1), (2, 4))
        with pytest.raises(BadState):
            d.arm(2, 4)                      # detached stays detached
        d.set_safety(SafetyConfig(max_pulse_ms=300, default_pulse_ms=100, cooldown_ms=0, arm_window_ms=100))
        token, _ = d.arm(1, 2)
        with pytest.raises(OutOfRange) as exc:
            d.fire(1, 2, token, pulse_ms=400)
        assert exc.value.field == "pulse_ms"
        token, _ = d.arm(1, 3)
        wait_board_ms(d, 150)
        with pytest.raises(NotArmed):
            d.fire(1, 3, token)              # arm window (100 ms) passed
        wait_board_ms(d, 30)
    log = board.log()
    fired = solenoid_pulses(log)             # every pin but servos, LED and HX711
    assert set(fired) == {"C0", "D2"}        # layer 2 slot 4 = A0 = PC0, layer 1 slot 1 = D2
    assert not any(log.high_at_end(p) for p in SOLENOID_PINS)
    assert len(fired["C0"]) == 1 and len(fired["D2"]) == 1
    err_c0 = fired["C0"][0][1] / US - 120_000
    err_d2 = fired["D2"][0][1] / US - 200_000
    assert abs(err_c0) <= DETACH_TOL_US and abs(err_d2) <= DETACH_TOL_US
    assert_one_solenoid_at_a_time(log)
    print(f"[{board.kind}] detach pulse errors {err_c0:.2f} us (120 ms), {err_d2:.2f} us (200 ms)")


def solenoid_pulses(log: PinLog) -> dict[str, list[tuple[int, int]]]:
    """High pulses of every logged pin that is not a servo, the LED or the HX711 (pins named from
    the pin map in config.h, not from the twin's table, so a wrong table cannot hide a pin)."""
    return {p: log.pulses(p) for p in log.edges if p not in NOT_SOLENOIDS and log.pulses(p)}


def assert_one_solenoid_at_a_time(log) -> None:
    pins = set(SOLENOID_PINS) | (set(log.edges) - NOT_SOLENOIDS)
    events = sorted((c, lvl, p) for p in pins for c, lvl in log.edges.get(p, []))
    on = set()
    for _, lvl, p in events:
        if lvl:
            on.add(p)
        else:
            on.discard(p)
        assert len(on) <= 1, f"two solenoids on at once: {on}"


def go_quiet_until_the_trip(d: Device, n: int) -> None:
    """The host goes quiet: only listen (reading sends nothing) until the n-th WATCHDOG event."""
    deadline = time.monotonic() + 10.0
    while sum(code == P.Event.WATCHDOG for _, code, _ in d.events) < n and time.monotonic() < deadline:
        d._poll(0.05)
    assert sum(code == P.Event.WATCHDOG for _, code, _ in d.events) == n, d.events


def test_watchdog_stops_servos_and_solenoid(board_factory):
    board = board_factory()
    with Device(board.url) as d:
        d.set_safety(SafetyConfig(watchdog_ms=WATCHDOG_TEST_MS, cooldown_ms=5000))
        d.set_stroke(1, Stroke.from_deg(0.1, 0.2, 0.0))
        d.start([1])
        wait_board_ms(d, WATCHDOG_TEST_MS + 100)   # heartbeats keep it running past the timeout
        assert d.status().running
        token, _ = d.arm(1, 6)
        d.fire(1, 6, token, pulse_ms=500)
        go_quiet_until_the_trip(d, 1)
        time.sleep(0.1)
        st = d.status()
        assert not st.running and st.watchdog_tripped and st.watchdog_trips == 1
        assert not st.solenoid_on and st.cooling     # the cut pulse still earns its cool-down
        d.start([1])                         # and the board still works
        restart_wire = codec.encode(bytes([d._seq, P.Cmd.START, 1]))
        assert d.status().running and not d.status().watchdog_tripped
        # A second trip drops an arming (window 2 s, far longer than the silence).
        token, _ = d.arm(1, 5)
        go_quiet_until_the_trip(d, 2)
        st = d.status()
        assert not st.running and not st.armed and st.watchdog_trips == 2
        with pytest.raises(NotArmed):
            d.fire(1, 5, token)
        d.stop()
        wait_board_ms(d, 50)
    log = board.log()
    (sol_rise, sol_width), = log.pulses("D7")     # layer 1 slot 6
    # The last frame from the host was FIRE: the watchdog cut the 500 ms pulse at the silence
    # limit, to its 1 ms tick (plus the FIRE reply's EEPROM write before the pulse, < 1 ms here).
    assert abs(sol_width / US / 1000 - WATCHDOG_TEST_MS) <= 2.0, sol_width / US / 1000
    assert solenoid_pulses(log).keys() == {"D7"}
    trip = sol_rise + sol_width
    pulses = [(r, w / US) for r, w in log.pulses("B1")]
    moving_before = [w for r, w in pulses if r < trip and abs(w - 1500) > 5]
    restart = log.arrival(restart_wire)
    after = [w for r, w in pulses if trip + FRAME < r < min(trip + 0.5 * F_CPU, restart)]
    assert moving_before and after
    assert all(abs(w - 1500) <= 1 for w in after), after
    assert_one_solenoid_at_a_time(log)


def test_bad_frames_get_error_replies_and_board_keeps_working(board_factory):
    board = board_factory()
    with Device(board.url) as d:
        good = codec.encode(P.request_data(200, P.Cmd.STATUS))
        # bad checksum
        bad = bytearray(good)
        bad[-2] ^= 0x01
        msgs = raw_exchange(d, bytes(bad))
        assert any(m.seq == 0 and m.type == P.Msg.ERROR and m.status == P.Status.CRC for m in msgs)
        # a broken frame (START inside a frame)
        msgs = raw_exchange(d, good[:5] + bytes([codec.START]) + b"\x01\x02" + bytes([codec.END]))
        assert any(m.type == P.Msg.ERROR and m.status == P.Status.FRAMING for m in msgs)
        # a frame three times longer than the receive buffer (51 content bytes): rejected once,
        # nothing overwritten (the heartbeat after it is answered)
        msgs = raw_exchange(d, bytes([codec.END, codec.START]) + bytes(range(1, 121)) + bytes(33)
                            + bytes([codec.END]))
        assert [m.status for m in msgs if m.type == P.Msg.ERROR] == [P.Status.FRAMING]
        assert d.heartbeat() >= 0
        # unknown command, wrong length
        with pytest.raises(UnknownCommand):
            _raw_cmd(d, 0x55, b"")
        with pytest.raises(BadLength):
            _raw_cmd(d, P.Cmd.STATUS, b"\x00")
        # values out of range, named
        with pytest.raises(OutOfRange) as exc:
            d._transact(P.Cmd.SET_STROKE, (3, 100, 500, 0, 4000, 0, 0, 1))
        assert exc.value.field == "layer"
        with pytest.raises(OutOfRange) as exc:
            d.set_stroke(1, Stroke.from_deg(0.1, 0.5, 0.0, 60.0))  # 2100 us > 2000 us
        assert exc.value.field == "amplitude_cdeg"
        # random garbage, then seeded single-byte corruptions of a heartbeat: none is executed
        rng = random.Random(6)
        d.port.write(bytes(rng.randrange(256) for _ in range(300)))
        hb = codec.encode(P.request_data(201, P.Cmd.HEARTBEAT))
        for _ in range(40):
            pos = rng.randrange(1, len(hb))
            v = rng.choice([x for x in range(256) if x != hb[pos]])
            msgs = raw_exchange(d, hb[:pos] + bytes([v]) + hb[pos + 1:])
            assert not any(m.seq == 201 and m.status == P.Status.OK for m in msgs)
            assert d.heartbeat() >= 0
        # a repeated request (same seq) is answered from the cache, not executed twice
        token, _ = d.arm(1, 4)
        fire = codec.encode(P.request_data(202, P.Cmd.FIRE, 1, 4, token, 50))
        r = [m for m in raw_exchange(d, fire + fire) if m.seq == 202]
        assert len(r) == 2 and r[0] == r[1] and r[0].status == P.Status.OK
        st = d.status()
        assert st.bad_frames >= 2 and st.detached == ((1, 4),)
        wait_board_ms(d, 80)
    assert len(board.log().pulses("D5")) == 1


def _raw_cmd(d: Device, cmd: int, body: bytes):
    """Send a request the typed API cannot build; raise what the driver would."""
    from featherstar.device.errors import rejection

    seq = d._next_seq()
    msgs = raw_exchange(d, codec.encode(bytes([seq, cmd]) + body))
    reply = [m for m in msgs if m.seq == seq and m.type == (cmd | P.REPLY_BIT)]
    assert len(reply) == 1, msgs
    if reply[0].status != P.Status.OK:
        raise rejection(reply[0].status, hex(cmd), None, reply[0].body[0] if reply[0].body else 0)
    return reply[0]


def test_robot_build_has_no_load_cell(board_factory):
    board = board_factory()
    with Device(board.url) as d:
        with pytest.raises(Unsupported):
            d.telemetry(True)
        with pytest.raises(Unsupported):
            d.tare(4)


def test_rig_samples_at_80_per_second_with_right_values(board_factory):
    board = board_factory(rig=True)
    stroke = Stroke.from_deg(0.1, 0.2, 0.0)
    with Device(board.url) as d:
        assert d.info.rig
        # A deferred TARE reply coming after another request must not take that request's place
        # in the repeat cache: a repeated HEARTBEAT still gets the HEARTBEAT's answer.
        tare_seq, hb_seq = d._next_seq(), d._next_seq()
        hb = codec.encode(P.request_data(hb_seq, P.Cmd.HEARTBEAT))
        d.port.write(codec.encode(P.request_data(tare_seq, P.Cmd.TARE, 4)) + hb)
        msgs: list[P.Reply] = []
        deadline = time.monotonic() + 10.0
        while not any(m.seq == tare_seq for m in msgs) and time.monotonic() < deadline:
            msgs += d._poll(0.05)
        assert [(m.seq, m.type) for m in msgs] == [(hb_seq, P.Cmd.HEARTBEAT | P.REPLY_BIT),
                                                   (tare_seq, P.Cmd.TARE | P.REPLY_BIT)]
        again = raw_exchange(d, hb)
        assert [(m.seq, m.type) for m in again] == [(hb_seq, P.Cmd.HEARTBEAT | P.REPLY_BIT)]
        offset = d.tare(8)
        d.telemetry(True)
        d.set_stroke(1, stroke)
        d.start([1])
        wait_board_ms(d, 1000)
        d.stop()
        d.telemetry(False)
        wait_board_ms(d, 30)
        samples = d.take_samples()
    pattern = [hx711_pattern(n) for n in range(64)]
    # Tare: the mean (C integer division) of 8 consecutive conversions.
    means = {int(np.trunc(sum(pattern[k:k + 8]) / 8)) for k in range(16)}
    assert offset in means
    assert len(samples) >= 70
    n = np.array([s.n for s in samples])
    assert np.all(np.diff(n) == 1), "samples were dropped"
    # Values: raw conversion n - 1 (the board counts from 1) less the tare.
    assert all(s.value + offset == hx711_pattern(s.n - 1) for s in samples)
    t = np.array([s.t_us for s in samples], dtype=float)
    interval = np.diff(t)
    rate = (len(t) - 1) / ((t[-1] - t[0]) * 1e-6)
    assert abs(rate - 80.0) <= 0.5, rate
    # Each sample is stamped when the main loop sees DOUT low: up to about a millisecond late
    # when the loop is busy computing the next servo frame or sending.
    assert np.all(np.abs(interval - 12500) <= SAMPLE_JITTER_US), interval
    # Stroke phase: within the period, advancing with the samples (to within a 20 ms frame).
    run = [s for s in samples if s.running and (s.cycle or s.phase_ms)]
    assert len(run) > 40
    period = round(stroke.period * 1000)
    assert all(0 <= s.phase_ms < period for s in run)
    st_ms = np.array([s.cycle * period + s.phase_ms for s in run])
    dt_ms = (np.array([s.t_us for s in run]) - run[0].t_us) / 1000.0
    assert np.max(np.abs((st_ms - st_ms[0]) - dt_ms)) <= 20 + 1
    conv = np.array([c for c, _, _ in board.log().hx711])
    assert np.all(np.abs(np.diff(conv) - F_CPU // 80) <= 1)
    print(f"[{board.kind}] HX711 samples: {len(samples)}, rate {rate:.3f}/s, interval "
          f"{interval.min():.0f}..{interval.max():.0f} us")


def test_refit_needs_the_magic_number(board_factory):
    board = board_factory()
    with Device(board.url) as d:
        d.detach(1, 5, pulse_ms=500)         # the longest pulse: margin for a slow host
        with pytest.raises(Busy):
            d.refit([(1, 5)])                # not while the pulse is on
        wait_board_ms(d, 520)
        with pytest.raises(OutOfRange) as exc:
            d._transact(P.Cmd.REFIT, (1 << 4, 0x1234))
        assert exc.value.field == "magic"
        assert d.status().detached == ((1, 5),)
        assert d.refit([(1, 5)]) == ()
        assert d.status().detached == ()


def random_requests(seed: int, count: int) -> list[bytes]:
    """Seeded request data blocks: configuration commands with edge-biased values or wrong
    lengths, unknown commands; nothing that moves a servo or a solenoid."""
    rng = random.Random(seed)
    cmds = [P.Cmd.HELLO, P.Cmd.HEARTBEAT, P.Cmd.STATUS, P.Cmd.SET_STROKE, P.Cmd.SET_SERVO, P.Cmd.SET_SAFETY]
    edges = {"B": [0, 1, 2, 3, 6, 7, 255], "b": [-128, -1, 0, 1, 2, 127], "H": [0, 1, 99, 100, 500, 501, 1000, 1500,
             2000, 2500, 2501, 4000, 9000, 9001, 10000, 60000, 65535], "h": [-32768, -9001, -9000, -301, -300, 0, 300,
             301, 9000, 9001, 32767]}
    out = []
    for i in range(count):
        seq = i % 250 + 1
        r = rng.random()
        if r < 0.1:
            out.append(bytes([seq, rng.choice([0x00, 0x04, 0x55, 0x7E, 0x80, 0xC0, 0xFE])]) + bytes(rng.randrange(3)))
            continue
        cmd = rng.choice(cmds)
        fmt = P.REQUEST[cmd]
        if r < 0.25:
            n = struct.calcsize(fmt) + rng.choice([-1, 1, 2])
            out.append(bytes([seq, cmd]) + bytes(rng.randrange(256) for _ in range(max(0, n))))
            continue
        fields = [rng.choice(edges[c]) for c in fmt[1:]]
        if cmd == P.Cmd.HELLO:
            fields = [1 if rng.random() < 0.8 else rng.choice([0, 2]), 0]
        out.append(bytes([seq, cmd]) + struct.pack(fmt, *fields))
    return out


def _answers(m: P.Reply, request: bytes) -> bool:
    return m.seq == request[0] and m.type == (request[1] | P.REPLY_BIT)


def test_random_requests_get_the_twins_answers(board_factory):
    """Every request gets exactly one reply, and the board's status codes (with details) are
    those of the Python twin's state machine fed the same requests."""
    from featherstar.device.twin import TwinBoard

    requests = random_requests(seed=6, count=120)
    reference = TwinBoard()
    expected = []
    for data in requests:
        msgs = [P.Reply.parse(r) for r in codec.decode_all(reference.receive(codec.encode(data)))[0]]
        expected.append([(m.status, m.body[:1] if m.status else b"") for m in msgs if _answers(m, data)])
    board = board_factory()
    got = []
    with Device(board.url) as d:
        d.port.write(codec.encode(bytes([255, P.Cmd.HELLO, 9, 0])))   # end the session: start as the twin
        drain(d, 0.1)
        for data in requests:
            d.port.write(codec.encode(data))
            msgs = []
            deadline = time.monotonic() + 3.0
            while not [m for m in msgs if _answers(m, data)] and time.monotonic() < deadline:
                msgs += d._poll(0.02)
            got.append([(m.status, m.body[:1] if m.status else b"") for m in msgs if _answers(m, data)])
        d.hello()
        assert d.status().bad_frames == 0
    assert all(len(g) == 1 for g in got), [(i, requests[i].hex(), g) for i, g in enumerate(got) if len(g) != 1]
    mismatch = [(i, requests[i].hex(), g, e) for i, (g, e) in enumerate(zip(got, expected)) if g != e]
    assert not mismatch, mismatch[:5]


def test_cli_device_commands_on_the_board(board_factory, capsys):
    """``featherstar device info|run|detach --json`` as the issue writes them, on both backends."""
    from featherstar.cli import main

    board = board_factory()
    assert main(["device", "info", "--port", board.url, "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["protocol"] == [L.PROTO_MAJOR, L.PROTO_MINOR] and info["rig"] is False
    assert info["status"]["detached"] == []
    assert main(["device", "run", "--port", board.url, "--layer", "1", "--rise", "0.1", "--fall", "0.5",
                 "--hold", "0", "--duration", "0.5", "--json"]) == 0
    run = json.loads(capsys.readouterr().out)
    assert run["board_time_ms"] > 0 and run["cycles"] == [run["board_time_ms"] // 600]
    assert run["status_before_stop"]["running_layers"] == [1] and not run["watchdog_tripped"]
    assert main(["device", "detach", "--port", board.url, "2:3", "--pulse-ms", "50", "--json"]) == 0
    det = json.loads(capsys.readouterr().out)
    assert det["pulse_ms"] == 50 and det["detached"] == ["2:3"]
    if board.kind == "simavr":   # the twin lives only while its port is open; the board runs on
        with Device(board.url) as d:
            wait_board_ms(d, 80)
        log = board.log()
        assert any(abs(w / US - 1500) > 5 for _, w in log.pulses("B1")), "the stroke never moved the servo"
        fired = solenoid_pulses(log)
        assert fired.keys() == {"B4"} and len(fired["B4"]) == 1    # layer 2 slot 3 = D12 = PB4
        assert abs(fired["B4"][0][1] / US - 50_000) <= DETACH_TOL_US
