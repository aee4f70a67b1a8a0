"""Messages of the featherstar serial protocol (firmware/PROTOCOL.md): codes and layouts.

Every number both sides share (message, status, event and flag codes, versions, geometry,
limits) comes from featherstar.device.limits, generated with the firmware's fs_limits.h from
firmware/protocol_limits.toml; this module names them and gives the layouts. All integers
little-endian. A request's data is ``[seq][cmd][body]``; a reply's
``[seq][cmd | REPLY_BIT][status][body]``; unsolicited messages
(samples, events, undecodable-frame errors) have seq 0.
"""

from __future__ import annotations

import dataclasses
import enum
import struct

from featherstar.device import limits
from featherstar.device.limits import N_LAYERS, N_SLOTS

REPLY_BIT = limits.REPLY_BIT


class Cmd(enum.IntEnum):
    HELLO = limits.CMD_HELLO
    HEARTBEAT = limits.CMD_HEARTBEAT
    STATUS = limits.CMD_STATUS
    SET_STROKE = limits.CMD_SET_STROKE
    SET_SERVO = limits.CMD_SET_SERVO
    START = limits.CMD_START
    STOP = limits.CMD_STOP
    ESTOP = limits.CMD_ESTOP
    CLEAR = limits.CMD_CLEAR
    STOP_LAYERS = limits.CMD_STOP_LAYERS
    ARM = limits.CMD_ARM
    FIRE = limits.CMD_FIRE
    SET_SAFETY = limits.CMD_SET_SAFETY
    REFIT = limits.CMD_REFIT
    TELEMETRY = limits.CMD_TELEMETRY
    TARE = limits.CMD_TARE


class Msg(enum.IntEnum):
    SAMPLE = limits.MSG_SAMPLE
    EVENT = limits.MSG_EVENT
    ERROR = limits.MSG_ERROR


class Status(enum.IntEnum):
    OK = limits.OK
    CRC = limits.ERR_CRC
    FRAMING = limits.ERR_FRAMING
    UNKNOWN_COMMAND = limits.ERR_UNKNOWN_COMMAND
    LENGTH = limits.ERR_LENGTH
    RANGE = limits.ERR_RANGE
    NOT_ARMED = limits.ERR_NOT_ARMED
    BUSY = limits.ERR_BUSY
    STATE = limits.ERR_STATE
    VERSION = limits.ERR_VERSION
    NO_SESSION = limits.ERR_NO_SESSION
    UNSUPPORTED = limits.ERR_UNSUPPORTED
    ESTOP = limits.ERR_ESTOP


class Event(enum.IntEnum):
    WATCHDOG = limits.EVENT_WATCHDOG
    PULSE_DONE = limits.EVENT_PULSE_DONE
    BOOT = limits.EVENT_BOOT


FLAG_RUNNING = limits.FLAG_RUNNING
FLAG_ARMED = limits.FLAG_ARMED
FLAG_TELEMETRY = limits.FLAG_TELEMETRY
FLAG_SOLENOID_ON = limits.FLAG_SOLENOID_ON
FLAG_WATCHDOG_TRIPPED = limits.FLAG_WATCHDOG_TRIPPED
FLAG_TARE_BUSY = limits.FLAG_TARE_BUSY
FLAG_COOLING = limits.FLAG_COOLING
FLAG_ESTOP = limits.FLAG_ESTOP
FEATURE_RIG = limits.FEATURE_RIG

#: struct formats of request bodies and OK-reply bodies, per command.
REQUEST = {
    Cmd.HELLO: "<BB",
    Cmd.HEARTBEAT: "<",
    Cmd.STATUS: "<",
    Cmd.SET_STROKE: "<BHHHHBhb",
    Cmd.SET_SERVO: "<BHHHhH",
    Cmd.START: "<B",
    Cmd.STOP: "<",
    Cmd.ESTOP: "<",
    Cmd.CLEAR: "<H",
    Cmd.STOP_LAYERS: "<B",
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
    Cmd.ESTOP: "<",
    Cmd.CLEAR: "<",
    Cmd.STOP_LAYERS: "<",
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
    Cmd.STOP_LAYERS: ("layer_mask",),
    Cmd.CLEAR: ("magic",),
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
    estop: bool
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
        cooling=bool(flags & FLAG_COOLING), estop=bool(flags & FLAG_ESTOP),
        running_layers=tuple(i + 1 for i in range(N_LAYERS) if mask >> i & 1),
        detached=detached, time_ms=t, layers=layers, bad_frames=bad, last_error=last_name,
        watchdog_trips=trips,
    )


def parse_sample(body: bytes) -> Sample:
    n, t_us, value, cycle, phase, flags = struct.unpack(SAMPLE, body)
    return Sample(n, t_us, value, cycle, phase, bool(flags & 1))
