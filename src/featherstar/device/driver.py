"""Host driver for the featherstar board: typed methods over pyserial's ``serial_for_url``.

A real port (``/dev/ttyACM0``), a simulated board's pseudo-terminal, ``loop://`` and the
``sim://`` twin are the same code path. Every request carries a sequence number; a lost reply
is retried with the same number (the board answers a repeat from its cache without executing
it twice); a broken link is reopened and the session handshaken again.
"""

from __future__ import annotations

import collections
import logging
import math
import struct
import time
from typing import TYPE_CHECKING, Callable, Iterable

import serial

from featherstar.device import codec
from featherstar.device import limits as L
from featherstar.device import protocol as P
from featherstar.device.config import SafetyConfig, ServoConfig
from featherstar.device.errors import (BadState, DeviceError, DeviceTimeout, NoSession, PortOptionError, ProtocolError,
                                      rejection)
from featherstar.errors import require_in_range, require_positive

if TYPE_CHECKING:  # only named in annotations: featherstar.stroke.profile imports numpy (issue 14)
    from featherstar.stroke import Stroke

log = logging.getLogger(__name__)

DEFAULT_BAUD = L.BAUD


def _ms(name: str, seconds: float, low: int = 0, high: int = L.PERIOD_MAX_MS) -> int:
    ms = int(round(require_in_range(name, seconds * 1000.0, low - 0.5, high + 0.4, "ms")))
    return ms


class Device:
    """A session with one board.

    Args:
        url: anything ``serial.serial_for_url`` opens (``/dev/ttyACM0``, ``sim://``, ...).
        timeout: seconds to wait for each reply.
        retries: resends of a request whose reply did not come.
        open_timeout: seconds to keep asking HELLO after opening (a real Uno resets on open and
            its bootloader takes about 1.5 s).
        reconnects: how often a broken link is reopened before giving up.
    """

    def __init__(self, url: str, *, timeout: float = 1.0, retries: int = 2, open_timeout: float = 5.0,
                 reconnects: int = 1, baudrate: int = DEFAULT_BAUD):
        self.url = url
        self.timeout = require_positive("reply timeout", timeout, "s")
        self.open_timeout = require_positive("open timeout", open_timeout, "s")
        if retries < 0 or reconnects < 0:
            raise ValueError(f"retries and reconnects must be >= 0, got {retries}, {reconnects}")
        self.retries = int(retries)
        self.reconnects = int(reconnects)
        self.baudrate = baudrate
        self._port: serial.SerialBase | None = None
        self._decoder = codec.FrameDecoder()
        self._seq = 0
        self.info: P.HelloInfo | None = None
        self._samples: collections.deque[P.Sample] = collections.deque(maxlen=100_000)
        self.events: list[tuple[float, P.Event | int, int]] = []
        self.board_errors = 0

    # ---- connection ------------------------------------------------------------------
    def open(self) -> "Device":
        """Open the port and handshake; on failure the port is closed again."""
        self._open_port()
        try:
            self.info = self._handshake(self.open_timeout)
        except BaseException:
            self.close()
            raise
        return self

    def close(self) -> None:
        if self._port is not None:
            try:
                self._port.close()
            except (OSError, serial.SerialException):
                pass
            self._port = None

    def __enter__(self) -> "Device":
        return self.open() if self._port is None else self

    def __exit__(self, *exc) -> None:
        self.close()

    def now(self) -> float:
        """The time [s] this session measures its timeouts and durations in: the port's own clock
        when it has one (``sim://?clock=virtual``: the board's time, which moves only while the
        host waits), else the wall clock (``time.monotonic``)."""
        clock = getattr(self._port, "host_clock", None)
        return float(clock()) if clock is not None else time.monotonic()

    @property
    def port(self) -> serial.SerialBase:
        if self._port is None:
            raise DeviceError(f"device {self.url} is not open")
        return self._port

    def _open_port(self) -> None:
        self.close()
        try:
            self._port = serial.serial_for_url(self.url, baudrate=self.baudrate, timeout=0.02,
                                               write_timeout=self.timeout)
        except (serial.SerialException, OSError, ValueError) as exc:
            cls = PortOptionError if isinstance(exc, ValueError) else DeviceError
            raise cls(f"cannot open device {self.url}: {exc}") from exc
        self._decoder = codec.FrameDecoder()

    def _handshake(self, within: float) -> P.HelloInfo:
        deadline = self.now() + within
        last: Exception | None = None
        while self.now() < deadline:
            try:
                body = self._transact(P.Cmd.HELLO, (L.PROTO_MAJOR, L.PROTO_MINOR),
                                      timeout=min(0.5, self.timeout), retries=0, reconnect=False)
                info = P.parse_hello(body)
                if info.protocol[0] != L.PROTO_MAJOR:
                    raise ProtocolError(f"board speaks protocol {info.protocol}, expected major {L.PROTO_MAJOR}")
                log.info("board %s: protocol %d.%d firmware %d.%d.%d%s", self.url, *info.protocol,
                         *info.firmware, " (rig)" if info.rig else "")
                return info
            except DeviceTimeout as exc:
                last = exc
        raise DeviceTimeout(f"no HELLO reply from {self.url} within {within:g} s") from last

    def reconnect(self) -> None:
        """Reopen the port and handshake again (board state such as arming may be lost)."""
        log.warning("reconnecting to %s", self.url)
        self._open_port()
        self.info = self._handshake(self.open_timeout)

    # ---- framing ---------------------------------------------------------------------
    def _next_seq(self) -> int:
        self._seq = self._seq % 255 + 1
        return self._seq

    def _write(self, data: bytes) -> None:
        self.port.write(codec.encode(data))
        self.port.flush()

    def _poll(self, wait: float) -> list[P.Reply]:
        """Read what arrives within ``wait`` s (at least one read); return replies, file the rest."""
        port = self.port
        out = []
        deadline = self.now() + wait
        while True:
            n = port.in_waiting
            chunk = port.read(n if n else 1)
            for r in self._decoder.feed(chunk):
                if isinstance(r, int):
                    log.debug("dropped a corrupted frame from the board")
                    continue
                try:
                    msg = P.Reply.parse(r)
                except ValueError:
                    continue
                if msg.seq == 0 and msg.type == P.Msg.SAMPLE:
                    try:
                        self._samples.append(P.parse_sample(msg.body))
                    except struct.error:
                        pass
                elif msg.seq == 0 and msg.type == P.Msg.EVENT and len(msg.body) == 2:
                    code, arg = msg.body
                    try:
                        code = P.Event(code)
                    except ValueError:
                        pass
                    self.events.append((self.now(), code, arg))
                    if code == P.Event.BOOT and self.info is not None:
                        log.warning("board %s restarted (reset flags 0x%02x)", self.url, arg)
                    else:
                        log.info("board event %s %d", getattr(code, "name", code), arg)
                else:
                    out.append(msg)
            if out or self.now() >= deadline:
                return out

    def _transact(self, cmd: P.Cmd, fields: Iterable[int] = (), *, timeout: float | None = None,
                  retries: int | None = None, reconnect: bool = True) -> bytes:
        timeout = self.timeout if timeout is None else timeout
        retries = self.retries if retries is None else retries
        fields = tuple(int(f) for f in fields)
        try:
            data = P.request_data(0, cmd, *fields)
        except struct.error as exc:
            raise ValueError(f"{cmd.name} fields {fields} do not fit the protocol: {exc}") from exc
        reconnects_left = self.reconnects if reconnect else 0
        seq = self._next_seq()
        data = bytes([seq]) + data[1:]
        attempt = 0
        rehandshake = reconnect and cmd != P.Cmd.HELLO
        while True:
            try:
                return self._exchange(cmd, seq, data, timeout)
            except NoSession:
                if not rehandshake:
                    raise
                # The board restarted (its watchdog, a power glitch): its session and any stroke
                # or arming are gone. Handshake again and send the request once more.
                rehandshake = False
                log.warning("board %s lost the session (it restarted); handshaking again", self.url)
                self.info = self._handshake(self.open_timeout)
                seq = self._next_seq()
                data = bytes([seq]) + data[1:]
            except DeviceTimeout:
                if attempt >= retries:
                    raise
                attempt += 1
                log.info("no reply to %s (seq %d), resending (%d/%d)", cmd.name, seq, attempt, retries)
            except _Resend:
                if attempt >= retries:
                    raise DeviceTimeout(f"board kept rejecting the frame of {cmd.name} as corrupted") from None
                attempt += 1
            except (serial.SerialException, OSError) as exc:
                if isinstance(exc, DeviceError) or reconnects_left <= 0:
                    if isinstance(exc, DeviceError):
                        raise
                    raise DeviceError(f"link to {self.url} failed during {cmd.name}: {exc}") from exc
                reconnects_left -= 1
                self.reconnect()

    def _exchange(self, cmd: P.Cmd, seq: int, data: bytes, timeout: float) -> bytes:
        self._write(data)
        deadline = self.now() + timeout
        while True:
            left = deadline - self.now()
            if left <= 0:
                raise DeviceTimeout(f"no reply to {cmd.name} from {self.url} within {timeout:g} s")
            for msg in self._poll(min(left, 0.05)):
                if msg.seq == 0 and msg.type == P.Msg.ERROR:
                    self.board_errors += 1
                    log.info("board could not decode a frame (%s)", _status_name(msg.status))
                    raise _Resend()
                if msg.seq != seq or msg.type != (cmd | P.REPLY_BIT):
                    log.debug("ignoring stale reply seq %d type 0x%02x", msg.seq, msg.type)
                    continue
                if msg.status != P.Status.OK:
                    detail = msg.body[0] if msg.body else 0
                    names = P.REQUEST_FIELDS.get(cmd, ())
                    field = names[detail] if msg.status == P.Status.RANGE and detail < len(names) else None
                    raise rejection(msg.status, cmd.name, field, detail)
                expected = struct.calcsize(P.REPLY[cmd])
                if len(msg.body) != expected:
                    raise ProtocolError(f"{cmd.name} reply body must be {expected} bytes, got {len(msg.body)}")
                return msg.body

    # ---- commands --------------------------------------------------------------------
    def hello(self) -> P.HelloInfo:
        """Version handshake; raises VersionMismatch if the board speaks another major version."""
        self.info = P.parse_hello(self._transact(P.Cmd.HELLO, (L.PROTO_MAJOR, L.PROTO_MINOR)))
        return self.info

    def heartbeat(self) -> int:
        """Keep the board's watchdog fed; returns its uptime [ms]."""
        return struct.unpack(P.REPLY[P.Cmd.HEARTBEAT], self._transact(P.Cmd.HEARTBEAT))[0]

    def status(self) -> P.BoardStatus:
        return P.parse_status(self._transact(P.Cmd.STATUS))

    def set_stroke(self, layer: int, stroke: Stroke, *, offset_deg: float = 0.0, direction: int = 1) -> None:
        """Send ``stroke`` for ``layer`` (1..2); times go in whole ms, angles in 0.01 deg."""
        layer = _layer(layer)
        if direction not in (1, -1):
            raise ValueError(f"stroke direction must be +1 or -1, got {direction!r}")
        rise = _ms("stroke rise time", stroke.rise, L.RISE_MIN_MS)
        fall = _ms("stroke fall time", stroke.fall, L.FALL_MIN_MS)
        hold = _ms("stroke hold time", stroke.hold, 0)
        if rise + fall + 2 * hold > L.PERIOD_MAX_MS:
            raise ValueError(f"stroke period must be <= {L.PERIOD_MAX_MS / 1000:g} s on the board, "
                             f"got {stroke.period:g} s")
        amp = int(round(math.degrees(stroke.amplitude) * 100))
        max_off = L.OFFSET_MAX_CDEG / 100
        off = int(round(require_in_range("stroke offset", offset_deg, -max_off, max_off, "deg") * 100))
        self._transact(P.Cmd.SET_STROKE, (layer, rise, fall, hold, amp, stroke.shape_code, off, direction))

    def set_servo(self, layer: int, config: ServoConfig) -> None:
        self._transact(P.Cmd.SET_SERVO, (_layer(layer), *config.wire()))

    def set_safety(self, config: SafetyConfig) -> None:
        self._transact(P.Cmd.SET_SAFETY, config.wire())

    def start(self, layers: Iterable[int] = (1,)) -> None:
        """Start the strokes of ``layers`` together (stroke time 0 at the next servo frame); while
        other layers run, ``layers`` join them at the running stroke time (protocol 1.1).

        Raises:
            EmergencyStopped: the board's emergency stop is latched (:meth:`clear_estop` first).
            Busy: one of ``layers`` runs already.
        """
        mask = _mask(layers, "start")
        self._transact(P.Cmd.START, (mask,))

    def stop(self, layers: Iterable[int] | None = None) -> None:
        """Stop ``layers`` (None: every layer), their servos to neutral from the next frame; the
        other layers run on at their stroke time (STOP_LAYERS, protocol 1.1)."""
        if layers is None:
            self._transact(P.Cmd.STOP)
            return
        self._needs_minor(1, "stopping single layers (STOP_LAYERS)")
        self._transact(P.Cmd.STOP_LAYERS, (_mask(layers, "stop"),))

    def estop(self) -> None:
        """Emergency stop: the board cuts every solenoid at once (a pulse under way too), sends the
        servos to neutral, drops any arming and latches, refusing START, ARM and FIRE until
        :meth:`clear_estop`, across resets too. A lost reply is resent like any request's; a
        repeated ESTOP acts again, which does no harm."""
        info = self.info
        if info is not None and info.protocol[0] == L.PROTO_MAJOR and info.protocol[1] < 1:
            # a board older than ESTOP still gets every stroke stopped; it has no latch and cannot
            # cut a pulse under way
            log.warning("board %s speaks protocol %d.%d, which has no ESTOP: sent STOP (a detach pulse under way "
                        "ends by the board's timer); flash the current firmware", self.url, *info.protocol)
            self._transact(P.Cmd.STOP)
            return
        self._transact(P.Cmd.ESTOP)

    def send_estop(self) -> bool:
        """Write one ESTOP frame at once (seq 0), without a reply and without waiting for a
        transaction another thread has under way: the board acts on it wherever it lands among
        that transaction's bytes, and its reply (seq 0) matches no request. For the console's
        button, followed by :meth:`estop` once the link is free. False if the port is closed or the
        write failed."""
        port = self._port
        if port is None or not getattr(port, "is_open", False):
            return False
        try:
            port.write(codec.encode(P.request_data(0, P.Cmd.ESTOP)))
            port.flush()
        except (OSError, serial.SerialException) as exc:
            log.warning("ESTOP could not be written to %s: %s", self.url, exc)
            return False
        return True

    def clear_estop(self) -> None:
        """End the board's emergency-stop latch (CLEAR with its magic number)."""
        self._needs_minor(1, "clearing the emergency stop (CLEAR)")
        self._transact(P.Cmd.CLEAR, (L.CLEAR_MAGIC,))

    def _needs_minor(self, minor: int, what: str) -> None:
        info = self.info
        if info is not None and info.protocol[0] == L.PROTO_MAJOR and info.protocol[1] < minor:
            raise DeviceError(f"{what} needs protocol {L.PROTO_MAJOR}.{minor}; the board speaks "
                              f"{info.protocol[0]}.{info.protocol[1]} (firmware {'.'.join(map(str, info.firmware))}): "
                              "flash the current firmware (featherstar device flash)")

    def arm(self, layer: int, slot: int) -> tuple[int, int]:
        """First step of a detach: returns (token, window [ms]).

        Raises:
            BadState: the slot is already detached (the board's STATE reply; PROTOCOL.md).
        """
        try:
            body = self._transact(P.Cmd.ARM, (_layer(layer), _slot(slot)))
        except BadState as exc:
            raise _already_detached("ARM", layer, slot, exc) from exc
        token, window = struct.unpack(P.REPLY[P.Cmd.ARM], body)
        return token, window

    def fire(self, layer: int, slot: int, token: int, pulse_ms: int | None = None) -> int:
        """Second step: energise the armed slot's solenoid; returns the pulse [ms] used."""
        pulse = 0 if pulse_ms is None else int(require_in_range("detach pulse", pulse_ms, 1, L.PULSE_HARD_MAX_MS, "ms"))
        try:
            body = self._transact(P.Cmd.FIRE, (_layer(layer), _slot(slot), token, pulse), retries=self.retries)
        except BadState as exc:
            raise _already_detached("FIRE", layer, slot, exc) from exc
        return struct.unpack(P.REPLY[P.Cmd.FIRE], body)[0]

    def detach(self, layer: int, slot: int, pulse_ms: int | None = None) -> int:
        """Arm and fire ``layer:slot`` (irreversible); returns the pulse [ms] used."""
        token, _ = self.arm(layer, slot)
        return self.fire(layer, slot, token, pulse_ms)

    def refit(self, targets: Iterable[tuple[int, int]]) -> tuple[tuple[int, int], ...]:
        """Tell the board that feathers were put back at ``targets`` ((layer, slot), ...);
        returns the slots still detached."""
        mask = 0
        for layer, slot in targets:
            mask |= 1 << P.solenoid_index(_layer(layer), _slot(slot))
        if not mask:
            raise ValueError("refit needs at least one LAYER:SLOT")
        left = struct.unpack(P.REPLY[P.Cmd.REFIT], self._transact(P.Cmd.REFIT, (mask, L.REFIT_MAGIC)))[0]
        return tuple((i // L.N_SLOTS + 1, i % L.N_SLOTS + 1) for i in range(L.N_LAYERS * L.N_SLOTS) if left >> i & 1)

    def telemetry(self, on: bool) -> None:
        """Start or stop the load-cell sample stream (rig build)."""
        self._transact(P.Cmd.TELEMETRY, (1 if on else 0,))

    def tare(self, samples: int = 16) -> int:
        """Average ``samples`` (1..64) load-cell readings as the new zero; returns it [counts]."""
        n = int(require_in_range("tare samples", samples, 1, L.TARE_MAX_SAMPLES))
        body = self._transact(P.Cmd.TARE, (n,), timeout=self.timeout + n / 10.0)
        return struct.unpack(P.REPLY[P.Cmd.TARE], body)[0]

    # ---- streams ---------------------------------------------------------------------
    def take_samples(self) -> list[P.Sample]:
        """Samples received so far (and forget them)."""
        out = list(self._samples)
        self._samples.clear()
        return out

    def keepalive(self, duration: float, interval: float = 0.2,
                  on_tick: Callable[[float], None] | None = None) -> None:
        """Send heartbeats every ``interval`` s for ``duration`` s, collecting samples between."""
        end = self.now() + duration
        while True:
            now = self.now()
            if now >= end:
                return
            self.heartbeat()
            if on_tick:
                on_tick(now)
            wait = min(interval, end - self.now())
            if wait > 0:
                self._poll(wait)


def _already_detached(command: str, layer: int, slot: int, exc: BadState) -> BadState:
    """ARM or FIRE answered STATE: the only reason the board gives is a detached slot."""
    return BadState(f"board rejected {command}: slot {layer}:{slot} is already detached (the board keeps "
                    f"detachments across resets; `featherstar device refit {layer}:{slot}` after putting a feather "
                    "back)", command, exc.field, exc.detail)


class _Resend(Exception):
    """The board reported our frame as corrupted: send it again."""


def _status_name(code: int) -> str:
    try:
        return P.Status(code).name
    except ValueError:
        return str(code)


def _layer(layer: int) -> int:
    if isinstance(layer, bool) or int(layer) != layer or not 1 <= layer <= L.N_LAYERS:
        raise ValueError(f"layer must be an integer in 1..{L.N_LAYERS}, got {layer!r}")
    return int(layer)


def _mask(layers: Iterable[int], what: str) -> int:
    """The layer mask of ``layers`` (1..N_LAYERS each); ValueError when empty."""
    mask = 0
    for layer in layers:
        mask |= 1 << (_layer(layer) - 1)
    if not mask:
        raise ValueError(f"{what} needs at least one layer")
    return mask


def _slot(slot: int) -> int:
    if isinstance(slot, bool) or int(slot) != slot or not 1 <= slot <= L.N_SLOTS:
        raise ValueError(f"slot must be an integer in 1..{L.N_SLOTS}, got {slot!r}")
    return int(slot)


def parse_target(text: str) -> tuple[int, int]:
    """``"LAYER:SLOT"`` -> (layer, slot), checked."""
    try:
        a, b = text.split(":")
        return _layer(int(a)), _slot(int(b))
    except ValueError as exc:
        raise ValueError(f"detach target must be LAYER:SLOT with layer 1..{L.N_LAYERS}, slot 1..{L.N_SLOTS}, "
                         f"got {text!r}") from exc
