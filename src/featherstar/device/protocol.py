"""Messages of the featherstar serial protocol (firmware/PROTOCOL.md): codes and layouts.

Mirrors firmware/featherstar/fs_protocol.h; the numbers both sides share (versions, geometry,
limits) are in featherstar.device.limits, generated from firmware/protocol_limits.toml. All
integers little-endian. A request's data is
``[seq][cmd][body]``; a reply's ``[seq][cmd | 0x80][status][body]``; unsolicited messages
(samples, events, undecodable-frame errors) have seq 0.
"""

from __future__ import annotations

import dataclasses
import enum
import struct

from featherstar.device.limits import N_LAYERS, N_SLOTS

REPLY_BIT = 0x80


class Cmd(enum.IntEnum):
    HELLO = 0x01
    HEARTBEAT = 0x02
    STATUS = 0x03
    SET_STROKE = 0x10
    SET_SERVO = 0x11
    START = 0x12
    STOP = 0x13
    ARM = 0x20
    FIRE = 0x21
    SET_SAFETY = 0x22
    REFIT = 0x23
    TELEMETRY = 0x30
    TARE = 0x31


class Msg(enum.IntEnum):
    SAMPLE = 0x40
    EVENT = 0x41
    ERROR = 0xFF


class Status(enum.IntEnum):
    OK = 0
    CRC = 1
    FRAMING = 2
    UNKNOWN_COMMAND = 3
    LENGTH = 4
    RANGE = 5
    NOT_ARMED = 6
    BUSY = 7
    STATE = 8
    VERSION = 9
    NO_SESSION = 10
    UNSUPPORTED = 11


class Event(enum.IntEnum):
    WATCHDOG = 1
    PULSE_DONE = 2
    BOOT = 3


FLAG_RUNNING = 0x01
FLAG_ARMED = 0x02
FLAG_TELEMETRY = 0x04
FLAG_SOLENOID_ON = 0x08
FLAG_WATCHDOG_TRIPPED = 0x10
FLAG_TARE_BUSY = 0x20
FLAG_COOLING = 0x40
FEATURE_RIG = 0x01

#: struct formats of request bodies and OK-reply bodies, per command.
REQUEST = {
    Cmd.HELLO: "<BB",
    Cmd.HEARTBEAT: "<",
    Cmd.STATUS: "<",
    Cmd.SET_STROKE: "<BHHHHBhb",
    Cmd.SET_SERVO: "<BHHHhH",
    Cmd.START: "<B",
    Cmd.STOP: "<",
    Cmd.ARM: "<BB",
    Cmd.FIRE: "<BBHH",
    Cmd.SET_SAFETY: "<HHHHH",
    Cmd.REFIT: "<HH",
    Cmd.TELEMETRY: "<B",
    Cmd.TARE: "<B",
}
REPLY = {
    Cmd.HELLO: "<BBBBBBBBHH",
    Cmd.HEARTBEAT: "<I",
    Cmd.STATUS: "<BBHI" + "HHhH" * N_LAYERS + "HBB",
    Cmd.SET_STROKE: "<",
    Cmd.SET_SERVO: "<",
    Cmd.START: "<",
    Cmd.STOP: "<",
    Cmd.ARM: "<HH",
    Cmd.FIRE: "<H",
    Cmd.SET_SAFETY: "<",
    Cmd.REFIT: "<H",
    Cmd.TELEMETRY: "<",
    Cmd.TARE: "<i",
}
SAMPLE = "<HIiHHB"
EVENT = "<BB"
#: Field names of each request, for error messages ("value out of range: rise_ms").
REQUEST_FIELDS = {
    Cmd.HELLO: ("major", "minor"),
    Cmd.SET_STROKE: ("layer", "rise_ms", "fall_ms", "hold_ms", "amplitude_cdeg", "shape",
                     "offset_cdeg", "direction"),
    Cmd.SET_SERVO: ("layer", "min_us", "max_us", "center_us", "trim_us", "scale_cus_per_deg"),
    Cmd.START: ("layer_mask",),
    Cmd.ARM: ("layer", "slot"),
    Cmd.FIRE: ("layer", "slot", "token", "pulse_ms"),
    Cmd.SET_SAFETY: ("default_pulse_ms", "max_pulse_ms", "cooldown_ms", "arm_window_ms",
                     "watchdog_ms"),
    Cmd.REFIT: ("mask", "magic"),
    Cmd.TELEMETRY: ("on",),
    Cmd.TARE: ("samples",),
}


def request_data(seq: int, cmd: Cmd, *fields: int) -> bytes:
    """The data block of a request."""
    return bytes([seq & 0xFF, int(cmd)]) + struct.pack(REQUEST[cmd], *fields)


def solenoid_index(layer: int, slot: int) -> int:
    """Bit / solenoid index of (layer 1..2, slot 1..6)."""
    return (layer - 1) * N_SLOTS + (slot - 1)


@dataclasses.dataclass(frozen=True)
class Reply:
    """A decoded board -> host message."""

    seq: int
    type: int
    status: int
    body: bytes

    @classmethod
    def parse(cls, data: bytes) -> "Reply":
        if len(data) < 3:
            raise ValueError(f"board message must be >= 3 bytes, got {len(data)}")
        return cls(data[0], data[1], data[2], bytes(data[3:]))


@dataclasses.dataclass(frozen=True)
class HelloInfo:
    """HELLO reply: protocol and firmware versions and the board's build."""

    protocol: tuple[int, int]
    firmware: tuple[int, int, int]
    rig: bool
    n_layers: int
    n_slots: int
    frame_us: int
    pulse_hard_max_ms: int


@dataclasses.dataclass(frozen=True)
class LayerStatus:
    """Per-layer stroke state: cycle count, phase [ms] in the period, angle [deg], pulse [us]."""

    cycle: int
    phase_ms: int
    angle_deg: float
    pulse_us: int


@dataclasses.dataclass(frozen=True)
class BoardStatus:
    """STATUS reply."""

    running: bool
    armed: bool
    telemetry: bool
    solenoid_on: bool
    watchdog_tripped: bool
    tare_busy: bool
    cooling: bool
    running_layers: tuple[int, ...]
    detached: tuple[tuple[int, int], ...]
    time_ms: int
    layers: tuple[LayerStatus, ...]
    bad_frames: int
    last_error: str
    watchdog_trips: int

    def as_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["detached"] = [f"{a}:{b}" for a, b in self.detached]
        return d


@dataclasses.dataclass(frozen=True)
class Sample:
    """One load-cell sample: counter, board time [us], net counts (raw - tare), stroke cycle and phase."""

    n: int
    t_us: int
    value: int
    cycle: int
    phase_ms: int
    running: bool


def parse_hello(body: bytes) -> HelloInfo:
    v = struct.unpack(REPLY[Cmd.HELLO], body)
    return HelloInfo((v[0], v[1]), (v[2], v[3], v[4]), bool(v[5] & FEATURE_RIG), v[6], v[7], v[8], v[9])


def parse_status(body: bytes) -> BoardStatus:
    v = struct.unpack(REPLY[Cmd.STATUS], body)
    flags, mask, det, t = v[:4]
    layers = tuple(
        LayerStatus(v[4 + 4 * i], v[5 + 4 * i], v[6 + 4 * i] / 100.0, v[7 + 4 * i]) for i in range(N_LAYERS)
    )
    bad, last, trips = v[4 + 4 * N_LAYERS:]
    detached = tuple((i // N_SLOTS + 1, i % N_SLOTS + 1) for i in range(N_LAYERS * N_SLOTS) if det >> i & 1)
    try:
        last_name = Status(last).name
    except ValueError:
        last_name = str(last)
    return BoardStatus(
        running=bool(flags & FLAG_RUNNING), armed=bool(flags & FLAG_ARMED),
        telemetry=bool(flags & FLAG_TELEMETRY), solenoid_on=bool(flags & FLAG_SOLENOID_ON),
        watchdog_tripped=bool(flags & FLAG_WATCHDOG_TRIPPED), tare_busy=bool(flags & FLAG_TARE_BUSY),
        cooling=bool(flags & FLAG_COOLING),
        running_layers=tuple(i + 1 for i in range(N_LAYERS) if mask >> i & 1),
        detached=detached, time_ms=t, layers=layers, bad_frames=bad, last_error=last_name,
        watchdog_trips=trips,
    )


def parse_sample(body: bytes) -> Sample:
    n, t_us, value, cycle, phase, flags = struct.unpack(SAMPLE, body)
    return Sample(n, t_us, value, cycle, phase, bool(flags & 1))
