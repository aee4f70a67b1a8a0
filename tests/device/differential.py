"""The differential runner: one scripted session against the firmware in simavr and the sim://
twin on one time base, and the comparison of everything both sent (tests/device/
test_device_differential.py; scenarios in differential_scenarios.py).

Time base: a step says when (board time, us since reset) the host starts sending its bytes.
The harness (``featherstar-hil --script - --out -``) runs the firmware to that cycle and puts byte
i of the send into the UART at t + (i + 1) character times of 115200 baud 8N1; the twin's clock
is advanced to the same instants and gets each byte then (``TwinBoard.advance`` then
``receive``), so both see a frame complete at the cycle its last byte is received. Both run in
lockstep (the harness answers each script line when it has reached its time), so a FIRE step
can carry the token of the ARM before it on each side.

What is compared, exactly unless said here: every message each side sent, in order (seq, type,
status, body), and the window (the step during which it began: the TX write of its first byte,
the twin's emission) of each unsolicited message, a timed event (watchdog, pulse end) that
moves by a step would be a divergence. The servo pulses (frame number, width in 0.5 us ticks)
and the solenoid pulses (pin, width in ms, the window it began in). Masked, with reasons:

- ARM's token (compared only as non-zero): both compute it from micros() at the ARM, and the
  firmware's micros() then includes its own latency between the frame's last byte and the
  dispatch (some 100-300 us of main loop and decoding), which the twin, acting at the byte's
  arrival, does not model; the low bits differ on every ARM. Each side's FIRE uses its own token.
- HEARTBEAT's uptime_ms within UPTIME_TOL_MS, plus 1 ms behind for every FIRE the firmware has
  carried out: the firmware counts the 1 kHz Timer2 tick, which starts when hw_init runs (some
  70 us after reset) and restarts its phase at every FIRE (TCNT2 = 0, so that the pulse lasts
  exactly its ms), losing the part of a millisecond under way each time; the twin's is the exact
  board time. (A fixed 1 ms held only by where in its millisecond each FIRE happened to land: an
  unrelated change of the firmware's code timing gave 2 ms after two FIREs.)
"""

from __future__ import annotations

import dataclasses
import io
import struct
import subprocess
from pathlib import Path
from typing import Callable, Union

from device_boards import F_CPU, HARNESS, ROBOT_ELF, PinLog
from featherstar.device import codec
from featherstar.device import protocol as P
from featherstar.device.limits import CLEAR_MAGIC, PROTO_MAJOR, PROTO_MINOR, SERVO_FRAME_US
from featherstar.device.twin.board import TwinBoard
from featherstar.device.twin.pinlog import SERVO_PINS, SOLENOID_PINS

BAUD = 115_200
#: See the module docstring: the firmware's ms tick against the twin's exact clock.
UPTIME_TOL_MS = 1
#: A servo pulse's width, firmware against twin [cycles]: the firmware ends a pulse in a busy-wait
#: on TCNT1 (one 0.5 us tick = 8 cycles) whose pass takes several cycles, so its falling edge lands
#: up to about a tick after the exact one (9 cycles seen); a pulse computed one tick off would
#: still be caught, in STATUS pulse_us, which is compared exactly.
SERVO_EDGE_TOL_CYCLES = 12
#: A solenoid's edges, firmware against twin [cycles]: the firmware switches a coil on (FIRE) or
#: off (ESTOP, a watchdog trip) from its main loop, within 1 ms of the request's last byte
#: (PROTOCOL.md; 66-300 us seen), the twin at that byte; a pulse that ends on its own is timed by
#: the 1 kHz tick on the firmware, to within 30 us (test_device_board.DETACH_TOL_US).
ACT_TOL_CYCLES = 1000 * (F_CPU // 1_000_000)
FRAME_CYCLES = SERVO_FRAME_US * (F_CPU // 1_000_000)
US = F_CPU // 1_000_000


def rx_cycle(start: int, i: int) -> int:
    """Cycle at which byte ``i`` of a send starting at cycle ``start`` is received (as the harness)."""
    return start + (i + 1) * F_CPU * 10 // BAUD


# ---- scenario steps ------------------------------------------------------------------------
class Context:
    """One side's session state that later steps may use: the next seq, the last ARM's token."""

    def __init__(self) -> None:
        self.seq = 0
        self.token = 0

    def next_seq(self) -> int:
        self.seq = self.seq % 255 + 1
        return self.seq


Wire = Union[bytes, Callable[[Context], bytes]]


@dataclasses.dataclass(frozen=True)
class Step:
    """At board time ``t_ms`` the host starts sending ``wire`` (bytes, or a function of the
    side's Context); ``label`` names it in a difference report."""

    t_ms: float
    wire: Wire
    label: str

    def bytes_for(self, ctx: Context) -> bytes:
        return self.wire(ctx) if callable(self.wire) else self.wire


ARMED = object()  #: FIRE's token: the one this side's last ARM returned


def req(cmd: P.Cmd, *fields: int, seq: int | None = None, body: bytes | None = None) -> Callable[[Context], bytes]:
    """A request frame; seq from the session's counter unless given; ``body`` replaces the fields'."""

    def wire(ctx: Context) -> bytes:
        s = ctx.next_seq() if seq is None else seq
        data = bytes([s, int(cmd)]) + (body if body is not None else struct.pack(P.REQUEST[cmd], *fields))
        return codec.encode(data)

    wire.__name__ = cmd.name
    return wire


def fire(layer: int, slot: int, token=ARMED, pulse_ms: int = 0, xor: int = 0) -> Callable[[Context], bytes]:
    """FIRE with this side's last token (``ARMED``, xor ``xor``: a wrong one) or a fixed one."""

    def wire(ctx: Context) -> bytes:
        tok = (ctx.token ^ xor) if token is ARMED else token
        return req(P.Cmd.FIRE, layer, slot, tok & 0xFFFF, pulse_ms)(ctx)

    return wire


def hello() -> Callable[[Context], bytes]:
    return req(P.Cmd.HELLO, PROTO_MAJOR, PROTO_MINOR)


def stroke(layer: int = 1, rise: int = 200, fall: int = 200, hold: int = 100, amp_cdeg: int = 3000,
           shape: int = 0, offset: int = 0, direction: int = 1) -> Callable[[Context], bytes]:
    return req(P.Cmd.SET_STROKE, layer, rise, fall, hold, amp_cdeg, shape, offset, direction)


def clear() -> Callable[[Context], bytes]:
    return req(P.Cmd.CLEAR, CLEAR_MAGIC)


class Script:
    """A scenario's steps, written as ``s.at(t_ms, wire, label)``; ``end_ms`` ends it."""

    def __init__(self, name: str, end_ms: float = 0.0):
        self.name = name
        self._steps: list[Step] = []
        self.end_ms = end_ms

    @property
    def steps(self) -> list[Step]:
        """The steps in time order (steps at one time in the order they were added)."""
        return sorted(self._steps, key=lambda s: s.t_ms)

    def at(self, t_ms: float, wire: Wire, label: str = "") -> "Script":
        self._steps.append(Step(t_ms, wire, label or getattr(wire, "__name__", "raw")))
        return self

    def every(self, t0_ms: float, t1_ms: float, dt_ms: float, wire: Wire, label: str = "") -> "Script":
        """The same step from t0 to t1 (excluded) every dt."""
        k = 0
        while t0_ms + k * dt_ms < t1_ms:
            self.at(t0_ms + k * dt_ms, wire, label)
            k += 1
        return self

    def end(self) -> float:
        return max(self.end_ms, max((s.t_ms for s in self._steps), default=0.0) + 50.0)


# ---- traces --------------------------------------------------------------------------------
@dataclasses.dataclass
class Message:
    window: int        # index of the step during which it began (-1: before the first)
    cycle: int         # when it began
    data: bytes | None  # None: not a frame (bytes the host could not decode)

    def key(self) -> tuple:
        return (self.window, self.data)


@dataclasses.dataclass
class Trace:
    """What one side sent: messages, servo pulses [(frame, width ticks)], solenoid pulses."""

    side: str
    messages: list[Message]
    servo: dict[str, list[tuple[int, int]]]
    solenoid: list[tuple[str, int, int]]   # (pin, start cycle, width cycles)
    late_bytes: int = 0


def _decode_stream(tx: list[tuple[int, int]]) -> list[tuple[int, bytes | None]]:
    """Frames in the board's byte stream [(cycle, byte)], each with the cycle of its first byte."""
    dec = codec.FrameDecoder()
    out: list[tuple[int, bytes | None]] = []
    start = None
    for cycle, b in tx:
        if start is None or dec.state == dec._IDLE:
            start = cycle
        r = dec.feed_byte(b)
        if isinstance(r, (bytes, bytearray)):
            out.append((start, bytes(r)))
            start = None
        elif isinstance(r, int):
            out.append((start, None))
            start = None
    return out


def _windows(steps: list[Step], cycle: int) -> int:
    w = -1
    for i, s in enumerate(steps):
        if round(s.t_ms * 1000) * US <= cycle:
            w = i
    return w


def _trace(side: str, script: Script, tx: list[tuple[int, int]], pins: PinLog, late: int = 0) -> Trace:
    """A side's trace; servo pulses of the frames that began before the script's last one (the
    twin logs a frame's pulses when it begins, the firmware as they happen)."""
    steps = script.steps
    msgs = [Message(_windows(steps, c), c, d) for c, d in _decode_stream(tx)]
    last = round(script.end() * 1000) * US // FRAME_CYCLES - 1
    servo = {pin: [(r // FRAME_CYCLES, w) for r, w in pins.pulses(pin) if r // FRAME_CYCLES < last]
             for pin in SERVO_PINS}
    sol = sorted((pin, r, w) for pin in SOLENOID_PINS for r, w in pins.pulses(pin))
    return Trace(side, msgs, servo, sol, late)


# ---- the two sides ---------------------------------------------------------------------------
def _ctx_after(ctx: Context, out: list[tuple[int, int]], dec: codec.FrameDecoder) -> None:
    """Note the token of an OK ARM reply among the new output bytes."""
    for _, b in out:
        r = dec.feed_byte(b)
        arm_ok = isinstance(r, (bytes, bytearray)) and len(r) >= 5 and r[1] == P.Cmd.ARM | P.REPLY_BIT and r[2] == 0
        if arm_ok:
            ctx.token = struct.unpack_from("<H", r, 3)[0]


def run_firmware(script: Script, elf: Path = ROBOT_ELF) -> Trace:
    """The script against the firmware in simavr (the harness's scripted mode, in lockstep)."""
    proc = subprocess.Popen([str(HARNESS), str(elf), "--script", "-", "--out", "-"], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, bufsize=1)
    assert proc.stdin and proc.stdout
    ctx, dec = Context(), codec.FrameDecoder()
    tx: list[tuple[int, int]] = []
    lines: list[str] = []
    late = 0

    def command(t_us: int, what: str) -> None:
        nonlocal late
        proc.stdin.write(f"{t_us} {what}\n")
        proc.stdin.flush()
        new: list[tuple[int, int]] = []
        for line in proc.stdout:
            if line.startswith("@"):
                break
            if line.startswith("T "):
                _, c, b = line.split()
                new.append((int(c), int(b)))
            elif line.startswith("E "):
                lines.append(line)
            elif line.startswith("L "):
                late += 1
        else:
            raise AssertionError(f"the harness ended before {t_us} us (exit {proc.wait()})")
        tx.extend(new)
        _ctx_after(ctx, new, dec)

    steps = script.steps
    try:
        for s in steps:
            command(round(s.t_ms * 1000), "run")  # the replies so far, before the step's bytes are made
            command(round(s.t_ms * 1000), s.bytes_for(ctx).hex())
        command(round(script.end() * 1000), "run")
        proc.stdin.write(f"{round(script.end() * 1000)} end\n")
        proc.stdin.close()
        proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    pins = PinLog.read_lines(lines)
    return _trace("firmware", script, tx, pins, late)


def run_twin(script: Script) -> Trace:
    """The script against the twin, its clock on the harness's time base."""
    log = io.StringIO()
    board = TwinBoard(log_file=log, eeprom=None)
    ctx, dec = Context(), codec.FrameDecoder()
    tx: list[tuple[int, int]] = []
    pending: list[tuple[int, int]] = []  # (receive cycle, byte)
    wire_free = 0

    def emit(cycle: int, data: bytes) -> None:
        new = [(cycle, b) for b in data]
        tx.extend(new)
        _ctx_after(ctx, new, dec)

    def run_to(cycle: int) -> None:
        """Board jobs and host bytes in time order up to ``cycle`` (a job first at a tie)."""
        while True:
            job = board.next_time()
            nxt_byte = pending[0][0] if pending else None
            if nxt_byte is not None and nxt_byte <= cycle and nxt_byte < job * F_CPU - 0.5:
                c, b = pending.pop(0)
                emit(c, board.advance(c / F_CPU))
                emit(c, board.receive(bytes([b])))
            elif job * F_CPU <= cycle + 0.5:
                emit(round(job * F_CPU), board.advance(job))
            else:
                break
        emit(cycle, board.advance(cycle / F_CPU))

    emit(0, board.advance(0.0))  # the BOOT event
    for s in script.steps:
        at = round(s.t_ms * 1000) * US
        run_to(at)
        start = max(at, wire_free)
        data = s.bytes_for(ctx)
        pending.extend((rx_cycle(start, i), b) for i, b in enumerate(data))
        wire_free = start + len(data) * F_CPU * 10 // BAUD
    run_to(round(script.end() * 1000) * US)
    pins = PinLog.read_lines(log.getvalue().splitlines())
    return _trace("twin", script, tx, pins)


# ---- comparison ---------------------------------------------------------------------------
def normalise(data: bytes | None) -> tuple:
    """A message as compared: masked fields replaced (see the module docstring)."""
    if data is None:
        return ("undecodable",)
    seq, typ, status, body = data[0], data[1], data[2] if len(data) > 2 else -1, data[3:]
    if typ == P.Cmd.ARM | P.REPLY_BIT and status == P.Status.OK and len(body) == 4:
        token, window = struct.unpack("<HH", body)
        return (seq, typ, status, "token", token != 0, window)
    if typ == P.Cmd.HEARTBEAT | P.REPLY_BIT and status == P.Status.OK and len(body) == 4:
        return (seq, typ, status, "uptime")
    return (seq, typ, status, body.hex())


def uptime_ms(data: bytes | None) -> int | None:
    if data and data[1] == P.Cmd.HEARTBEAT | P.REPLY_BIT and data[2] == P.Status.OK and len(data) == 7:
        return struct.unpack_from("<I", data, 3)[0]
    return None


def describe(data: bytes | None) -> str:
    if data is None:
        return "undecodable bytes"
    try:
        kind = P.Cmd(data[1] & ~P.REPLY_BIT).name if data[1] & P.REPLY_BIT else P.Msg(data[1]).name
    except ValueError:
        kind = hex(data[1])
    try:
        st = P.Status(data[2]).name
    except (ValueError, IndexError):
        st = "?"
    extra = ""
    if data[1] == P.Cmd.STATUS | P.REPLY_BIT and data[2] == 0:
        extra = " " + str(P.parse_status(data[3:]))
    return f"seq {data[0]} {kind} {st} {data[3:].hex()}{extra}"


def differences(script: Script, fw: Trace, tw: Trace) -> list[str]:
    """Every difference between the two traces, in words (empty: none)."""
    out: list[str] = []

    def where(m: Message) -> str:
        s = script.steps[m.window] if m.window >= 0 else None
        return f"after step {m.window} ({s.label} at {s.t_ms} ms)" if s else "before the first step"

    fires = 0  # FIREs the firmware has carried out so far (each may put its uptime up to 1 ms behind)
    for i in range(max(len(fw.messages), len(tw.messages))):
        a = fw.messages[i] if i < len(fw.messages) else None
        b = tw.messages[i] if i < len(tw.messages) else None
        if a is None or b is None:
            m = a or b
            assert m is not None
            out.append(f"message {i}: only the {'firmware' if a else 'twin'} sent {describe(m.data)} {where(m)}")
            continue
        unsolicited = a.data is not None and a.data[0] == 0 and not a.data[1] & P.REPLY_BIT
        if normalise(a.data) != normalise(b.data) or (unsolicited and a.window != b.window):
            out.append(f"message {i}: firmware {describe(a.data)} {where(a)}; twin {describe(b.data)} {where(b)}")
            continue
        if a.data is not None and a.data[1] == P.Cmd.FIRE | P.REPLY_BIT and a.data[2] == P.Status.OK:
            fires += 1
        ua, ub = uptime_ms(a.data), uptime_ms(b.data)
        if ua is not None and ub is not None and not -UPTIME_TOL_MS <= ub - ua <= UPTIME_TOL_MS + fires:
            out.append(f"message {i}: HEARTBEAT uptime firmware {ua} ms, twin {ub} ms {where(a)} "
                       f"(allowed: twin ahead by at most {UPTIME_TOL_MS + fires} ms after {fires} FIRE)")
        if len(out) > 20:
            break
    for pin in SERVO_PINS:
        fa, fb = fw.servo[pin], tw.servo[pin]
        if len(fa) != len(fb):
            out.append(f"servo {pin}: firmware {len(fa)} pulses, twin {len(fb)}")
        for k, (x, y) in enumerate(zip(fa, fb)):
            if x[0] != y[0] or abs(x[1] - y[1]) > SERVO_EDGE_TOL_CYCLES:
                out.append(f"servo {pin} pulse {k}: firmware (frame, width) {x}, twin {y} [cycles]")
                break
    sa = [(p, _windows(script.steps, r)) for p, r, w in fw.solenoid]
    sb = [(p, _windows(script.steps, r)) for p, r, w in tw.solenoid]
    if sa != sb:
        out.append(f"solenoid pulses (pin, window): firmware {sa}, twin {sb}")
    for (p, ra, wa), (_, rb, wb) in zip(fw.solenoid, tw.solenoid):
        if abs(ra - rb) > ACT_TOL_CYCLES or abs(ra + wa - rb - wb) > ACT_TOL_CYCLES:
            out.append(f"solenoid {p}: firmware on {ra / US:.0f}-{(ra + wa) / US:.0f} us, twin {rb / US:.0f}-"
                       f"{(rb + wb) / US:.0f} us")
    if fw.late_bytes:
        out.append(f"{fw.late_bytes} host bytes found the firmware's UART still full (its timing is simavr's)")
    return out
