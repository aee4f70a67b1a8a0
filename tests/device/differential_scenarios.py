"""Scripted sessions for the differential test (test_device_differential.py): each a function
that returns a Script of steps ``at(t_ms, request)``, t in board time since reset. Steps are at
least STEP_MS apart unless they mean to pile up (a flood), and timed events (arm window,
watchdog, pulse end, stroke phases) are met with a margin of several ms, so that a difference
is one of logic, or of timing larger than the boards' latencies. A new scenario is a function
here and its name in SCENARIOS.
"""

from __future__ import annotations

import random

from differential import Script, clear, fire, hello, req, stroke
from featherstar.device import codec
from featherstar.device import protocol as P
from featherstar.device.limits import CLEAR_MAGIC, MAX_DATA, REFIT_MAGIC

C = P.Cmd
#: Spacing of ordinary steps [ms]: a STATUS reply (about 37 wire bytes) is on the wire for 3.5 ms.
STEP_MS = 6.0
T0 = 10.0  # first step [ms], after the firmware's setup


def _seq_of_steps(s: Script, t: float, wires, dt: float = STEP_MS) -> float:
    for w in wires:
        s.at(t, w)
        t += dt
    return t


def requests_valid() -> Script:
    """Every request with valid fields, before and after the session, and repeats."""
    s = Script("requests_valid")
    t = _seq_of_steps(s, T0, [req(C.STATUS), req(C.START, 1), req(C.ESTOP), hello(), req(C.HELLO, 9, 0),
                              req(C.STATUS), hello(), clear(), req(C.HEARTBEAT), req(C.STATUS)])
    t = _seq_of_steps(s, t, [stroke(1), stroke(2, 150, 250, 0, 2000, 1, -500, -1),
                             req(C.SET_SERVO, 1, 1000, 2000, 1500, 20, 1200),
                             req(C.SET_SERVO, 2, 900, 2100, 1450, -30, 800),
                             req(C.SET_SAFETY, 150, 300, 500, 1500, 800), req(C.START, 3), req(C.STATUS)])
    t = _seq_of_steps(s, t + 40, [req(C.HEARTBEAT, seq=77), req(C.HEARTBEAT, seq=77), req(C.STATUS),
                                  req(C.STOP_LAYERS, 2), req(C.STATUS)])
    t = _seq_of_steps(s, t + 30, [req(C.START, 2), req(C.STATUS), req(C.STOP), req(C.STATUS)])
    t = _seq_of_steps(s, t + 30, [req(C.ARM, 1, 2), fire(1, 2, pulse_ms=50), req(C.STATUS),
                                  req(C.TELEMETRY, 1), req(C.TARE, 8), req(C.TELEMETRY, 0)])
    t = _seq_of_steps(s, t + 60, [req(C.STATUS), req(C.REFIT, 0x002, REFIT_MAGIC), req(C.STATUS),
                                  req(C.ESTOP), req(C.STATUS), clear(), req(C.STATUS)])
    return s


def requests_out_of_range() -> Script:
    """Each field of each request out of range, wrong lengths and an unknown command."""
    s = Script("requests_out_of_range")
    bad = [
        stroke(0), stroke(3), stroke(1, rise=0), stroke(1, fall=0), stroke(1, 30000, 30000, 1000),
        stroke(1, amp_cdeg=4001), stroke(1, shape=2), stroke(1, offset=9001), stroke(1, offset=-9001),
        stroke(1, direction=0), stroke(1, amp_cdeg=4000, offset=9000),
        req(C.SET_SERVO, 0, 1000, 2000, 1500, 0, 1000), req(C.SET_SERVO, 1, 499, 2000, 1500, 0, 1000),
        req(C.SET_SERVO, 1, 2000, 2000, 1500, 0, 1000), req(C.SET_SERVO, 1, 1000, 2501, 1500, 0, 1000),
        req(C.SET_SERVO, 1, 1000, 2000, 2100, 0, 1000), req(C.SET_SERVO, 1, 1000, 2000, 1500, 301, 1000),
        req(C.SET_SERVO, 1, 1000, 2000, 1500, 0, 99), req(C.SET_SERVO, 1, 1000, 2000, 1500, 0, 5001),
        req(C.START, 0), req(C.START, 4), req(C.START, 1), req(C.STOP_LAYERS, 0), req(C.STOP_LAYERS, 4),
        req(C.CLEAR, 0x1234), req(C.ARM, 0, 1), req(C.ARM, 3, 1), req(C.ARM, 1, 0), req(C.ARM, 1, 7),
        req(C.FIRE, 0, 1, 0, 0), req(C.FIRE, 1, 7, 0, 0), req(C.FIRE, 1, 1, 1234, 0),
        req(C.SET_SAFETY, 0, 500, 1000, 2000, 1000), req(C.SET_SAFETY, 300, 200, 1000, 2000, 1000),
        req(C.SET_SAFETY, 200, 501, 1000, 2000, 1000), req(C.SET_SAFETY, 200, 500, 60001, 2000, 1000),
        req(C.SET_SAFETY, 200, 500, 1000, 99, 1000), req(C.SET_SAFETY, 200, 500, 1000, 10001, 1000),
        req(C.SET_SAFETY, 200, 500, 1000, 2000, 99), req(C.SET_SAFETY, 200, 500, 1000, 2000, 10001),
        req(C.REFIT, 0, REFIT_MAGIC), req(C.REFIT, 0x1000, REFIT_MAGIC), req(C.REFIT, 1, 0x1234),
        req(C.TELEMETRY, 2), req(C.TARE, 0), req(C.TARE, 65),
        req(C.STATUS, body=b"\x00"), req(C.HELLO, body=b"\x01"), req(C.SET_STROKE, body=bytes(12)),
        req(C.FIRE, body=bytes(7)), req(C.ESTOP, body=b"xyz"), req(C.CLEAR, body=b"\xea\xc1\x00"),
        req(C.ARM, body=b""),
    ]
    t = _seq_of_steps(s, T0, [hello()])
    t = _seq_of_steps(s, t, bad)
    t = _seq_of_steps(s, t, [clear(), stroke(1, amp_cdeg=4000, offset=1000),
                             req(C.SET_SERVO, 1, 1000, 1300, 1200, 0, 1000), req(C.STATUS)])
    for cmd in (0x00, 0x04, 0x17, 0x24, 0x32, 0x7E, 0x80, 0xFF):
        s.at(t, lambda ctx, cmd=cmd: codec.encode(bytes([ctx.next_seq(), cmd])), f"unknown {cmd:#x}")
        t += STEP_MS
    return s


#: One of each request, for the corruptions (FIRE with a token nobody armed).
CORRUPTED = [
    hello(), req(C.HEARTBEAT), req(C.STATUS), stroke(1), req(C.SET_SERVO, 1, 1000, 2000, 1500, 0, 1000),
    req(C.START, 1), req(C.STOP), req(C.STOP_LAYERS, 1), req(C.ESTOP), req(C.CLEAR, CLEAR_MAGIC),
    req(C.ARM, 1, 1), req(C.FIRE, 1, 1, 0x7E7D, 0), req(C.SET_SAFETY, 200, 500, 1000, 2000, 1000),
    req(C.REFIT, 1, REFIT_MAGIC), req(C.TELEMETRY, 1), req(C.TARE, 4),
]


def corruptions() -> Script:
    """Every byte of each request replaced by a (seeded) random value, one frame at a time,
    each followed by a STATUS (its bad_frames and last_error)."""
    rng = random.Random(20240611)
    s = Script("corruptions")
    t = _seq_of_steps(s, T0, [hello()])
    for make in CORRUPTED:
        for pos in range(1, 64):
            def wire(ctx, make=make, pos=pos, v=rng.randrange(256), special=rng.choice((0x7D, 0x7E, 0x7F))):
                frame = bytearray(make(ctx))
                if pos >= len(frame):
                    return b""
                frame[pos] = special if pos % 3 == 0 else (v if v != frame[pos] else v ^ 1)
                return bytes(frame)

            s.at(t, wire, f"corrupt {getattr(make, '__name__', '?')} byte {pos}")
            t += 2.0
        s.at(t, req(C.STATUS))
        t += STEP_MS
    return s


def framing_around_arm() -> Script:
    """Issue case 2: truncated, oversize and concatenated frames around an ARM; the 2 s window
    is met on both sides of its end."""
    s = Script("framing_around_arm")
    good = codec.encode(bytes([200, C.HEARTBEAT]))
    oversize = codec.encode(bytes([201, C.HEARTBEAT]) + bytes(MAX_DATA - 2))[:-1] + b"\x00\x00\x7f"
    long_content = bytes([0x7F, 0x7E]) + bytes(range(1, 60)) + b"\x7f"
    t = _seq_of_steps(s, T0, [hello(), req(C.ARM, 1, 1)])
    t = _seq_of_steps(s, t, [good[:4], good[:-1], oversize, long_content, good + good[1:],
                             bytes([0x7F, 0x7E, 0x7E]) + good, b"\x7d\x7d\x7f", req(C.STATUS)])
    s.at(1800.0, req(C.STATUS), "status inside the window")
    s.at(1850.0, fire(1, 1, pulse_ms=30), "fire inside the window")
    s.at(1900.0, req(C.STATUS))
    s.at(2000.0, req(C.ARM, 1, 2))
    s.at(2010.0, good[:5] + req(C.STATUS)(_const_ctx(50)))
    s.at(4005.0, req(C.STATUS), "5 ms past the window")
    s.at(4010.0, fire(1, 2, pulse_ms=30), "fire after the window")
    s.at(4020.0, req(C.STATUS))
    return s


class _const_ctx:
    """A Context with a fixed seq (for a frame built into raw bytes)."""

    def __init__(self, seq: int):
        self.seq, self.token = seq, 0

    def next_seq(self) -> int:
        return self.seq


def arm_window() -> Script:
    """ARM and FIRE: within the window, after it, a wrong token, a changed window, BUSY during
    the pulse and its cool-down, STATE on a detached slot, and REFIT."""
    s = Script("arm_window")
    _seq_of_steps(s, T0, [hello(), req(C.SET_SAFETY, 100, 300, 400, 500, 1000), req(C.ARM, 1, 3)])
    s.at(480.0, fire(1, 3, pulse_ms=100), "fire 460 ms after ARM (window 500)")
    s.at(490.0, req(C.STATUS))
    s.at(500.0, req(C.ARM, 1, 4))
    s.at(506.0, fire(1, 4), "fire during the pulse")
    s.at(620.0, req(C.STATUS), "in the cool-down")
    s.at(630.0, req(C.ARM, 1, 4))
    s.at(640.0, fire(1, 4, xor=1), "wrong token")
    s.at(650.0, req(C.ARM, 1, 4))
    s.at(1200.0, fire(1, 4), "fire 550 ms after ARM")
    s.at(1210.0, req(C.ARM, 1, 3), "ARM a detached slot")
    s.at(1220.0, fire(1, 3, token=1), "FIRE a detached slot")
    s.at(1230.0, req(C.ARM, 2, 6))
    s.at(1240.0, fire(2, 6, pulse_ms=301), "over max")
    s.at(1250.0, req(C.ARM, 2, 6))
    s.at(1260.0, fire(2, 6, pulse_ms=0), "default pulse, cool-down over")
    s.at(1300.0, req(C.STATUS))
    s.at(1400.0, req(C.REFIT, 0x804, REFIT_MAGIC))
    s.at(1410.0, req(C.ARM, 1, 3))
    s.at(1420.0, req(C.STATUS))
    s.at(1950.0, req(C.STATUS), "the window of 1410 expired")
    s.at(1960.0, req(C.HEARTBEAT))
    return s


def watchdog() -> Script:
    """Watchdog trips (one during a pulse) and recovery by START; heartbeats keep it fed."""
    s = Script("watchdog")
    _seq_of_steps(s, T0, [hello(), stroke(1, 100, 100, 50, 3000), req(C.SET_SAFETY, 200, 500, 100, 2000, 300),
                          req(C.START, 1)])
    s.every(100.0, 600.0, 100.0, req(C.HEARTBEAT))
    s.at(620.0, req(C.STATUS), "fed: running")
    s.at(1100.0, req(C.STATUS), "tripped 300 ms after 620")
    s.at(1110.0, req(C.START, 1), "recovery")
    s.at(1120.0, req(C.STATUS))
    s.at(1130.0, req(C.ARM, 1, 1))
    s.at(1140.0, fire(1, 1, pulse_ms=450), "a pulse the watchdog cuts")
    s.at(1300.0, req(C.STATUS), "pulse under way")
    s.at(1500.0, req(C.STATUS), "cut at 1420")
    s.at(1510.0, req(C.SET_SAFETY, 200, 500, 100, 2000, 150))
    s.at(1520.0, req(C.START, 1))
    s.at(1600.0, b"\x7f\x7e\x02\x01\x02\x00\x00\x7f", "a bad frame does not feed it")
    s.at(1760.0, req(C.STATUS), "tripped at 1670")
    return s


def bad_crc_heartbeats() -> Script:
    """Issue case 3: 1.6 s of heartbeats with a bad CRC every 50 ms, then a flood of them (one per
    1.2 ms: the ERROR replies keep up with it), then STATUS."""
    s = Script("bad_crc_heartbeats")

    def bad(ctx):
        w = bytearray(req(C.HEARTBEAT)(ctx))
        w[-2] ^= 0x01
        return bytes(w)

    _seq_of_steps(s, T0, [hello(), stroke(1), req(C.START, 1)])
    s.every(50.0, 1650.0, 50.0, bad, "bad heartbeat")
    s.at(1652.0, req(C.STATUS), "watchdog tripped meanwhile")
    s.every(1700.0, 1940.0, 1.2, bad, "flood")
    s.at(1950.0, req(C.STATUS))
    return s


def _next_frame(t_ms: float) -> float:
    """Start [ms] of the servo frame after time ``t_ms`` (frames every 20 ms from reset)."""
    return (t_ms // 20.0 + 1.0) * 20.0


def stop_phases() -> Script:
    """Issue case 1: STOP in each phase of the stroke (rise, hold at A, fall, hold at 0), STATUS
    right after (the frame under way keeps its pulse) and in the next frame; START again;
    STOP_LAYERS and START joining the running layer."""
    s = Script("stop_phases")
    # period = 200 + 200 + 2 x 100 = 600 ms: rise 0-200, hold 200-300, fall 300-500, rest 500-600
    t = _seq_of_steps(s, T0, [hello(), stroke(1), stroke(2, 100, 300, 50, 2500, 1, 500, -1), req(C.START, 3)])
    start = _next_frame(34.0 + 1.0)  # stroke time 0: the frame after START's reply
    for k, phase in enumerate((93.0, 251.0, 407.0, 553.0)):
        t_stop = start + phase
        s.at(t_stop - 40, req(C.HEARTBEAT))
        s.at(t_stop, req(C.STOP), f"STOP at stroke time {phase:g}")
        s.at(t_stop + 1.5, req(C.STATUS), "right after STOP")
        s.at(t_stop + 25.0, req(C.STATUS), "next frame")
        s.at(t_stop + 60.0, req(C.START, 3), "START again")
        start = _next_frame(t_stop + 60.0 + 1.0)
    s.every(start + 20.0, 6000.0, 200.0, req(C.HEARTBEAT))
    # layer 2 alone, layer 1 stopped and joining again in each phase of the running stroke
    t = start + 700.0
    for phase in (50.0, 250.0, 420.0, 570.0):
        t_join = t + phase
        s.at(t_join - 100.0, req(C.STOP_LAYERS, 1), "layer 1 stops, 2 runs")
        s.at(t_join - 98.0, req(C.STATUS))
        s.at(t_join - 70.0, req(C.STATUS), "next frame")
        s.at(t_join, req(C.START, 1), f"layer 1 joins 2 at stroke time {phase:g} + a cycle")
        s.at(t_join + 6.0, req(C.STATUS))
        s.at(t_join + 31.0, req(C.STATUS), "next frame")
        t += 600.0
    s.at(t + 10.0, req(C.STOP_LAYERS, 3))
    s.at(t + 16.0, req(C.STATUS))
    s.end_ms = t + 60.0
    return s


def estop_clear() -> Script:
    """ESTOP while running and during a pulse: START, ARM, FIRE refused, STOP and settings still
    work, a bad CLEAR, CLEAR, and a START that works again."""
    s = Script("estop_clear")
    _seq_of_steps(s, T0, [hello(), stroke(1), req(C.START, 1), req(C.ARM, 1, 5)])
    s.at(100.0, fire(1, 5, pulse_ms=400))
    s.at(213.0, req(C.ESTOP, body=b"\x01\x02"), "ESTOP with a body, during the pulse")
    s.at(214.5, req(C.STATUS), "right after")
    _seq_of_steps(s, 240.0, [req(C.STATUS), req(C.START, 1), req(C.ARM, 1, 6), fire(1, 6, token=5), req(C.STOP),
                             stroke(2), req(C.HEARTBEAT), req(C.CLEAR, 0xC1EB), req(C.STATUS),
                             req(C.ESTOP, seq=9), req(C.ESTOP, seq=9), clear(), req(C.STATUS)])
    s.at(1300.0, req(C.STATUS), "cool-down over")
    _seq_of_steps(s, 1310.0, [req(C.START, 1), req(C.ARM, 1, 6), fire(1, 6, pulse_ms=20), req(C.STATUS)])
    s.at(1500.0, req(C.ESTOP))
    s.at(1502.0, req(C.STATUS))
    s.at(1530.0, req(C.STATUS))
    return s


SCENARIOS = {f.__name__: f for f in (requests_valid, requests_out_of_range, corruptions, framing_around_arm,
                                     arm_window, watchdog, bad_crc_heartbeats, stop_phases, estop_clear)}
