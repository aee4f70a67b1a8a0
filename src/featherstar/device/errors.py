"""Device exceptions. All are OSError subclasses (a device is I/O); a timeout is a TimeoutError;
a value the board refuses as out of range is also a ValueError."""

from __future__ import annotations

from featherstar.device.protocol import Status
from featherstar.errors import FeatherstarError


class DeviceError(FeatherstarError, OSError):
    """Something went wrong talking to the board."""


class PortOptionError(DeviceError, ValueError):
    """The port's URL cannot be opened as given (a bad ``sim://`` option or EEPROM file): bad
    input rather than a failing board, so also a ValueError."""


class DeviceTimeout(DeviceError, TimeoutError):
    """The board did not answer in time."""


class ProtocolError(DeviceError):
    """The board answered something the protocol does not allow (or another version)."""


class DeviceRejected(DeviceError):
    """The board answered a request with an error reply.

    Attributes: ``status`` (protocol status code), ``command`` (name), ``field`` (the offending
    field's name for out-of-range errors, else None), ``detail`` (the reply's detail byte).
    """

    status = Status.OK

    def __init__(self, message: str, command: str = "", field: str | None = None, detail: int = 0):
        super().__init__(message)
        self.command = command
        self.field = field
        self.detail = detail


class ChecksumRejected(DeviceRejected):
    status = Status.CRC


class FramingRejected(DeviceRejected):
    status = Status.FRAMING


class UnknownCommand(DeviceRejected):
    status = Status.UNKNOWN_COMMAND


class BadLength(DeviceRejected):
    status = Status.LENGTH


class OutOfRange(DeviceRejected, ValueError):
    """A value the board refused as out of range: also a ValueError, like the host's own checks."""

    status = Status.RANGE


class NotArmed(DeviceRejected):
    status = Status.NOT_ARMED


class Busy(DeviceRejected):
    status = Status.BUSY


class BadState(DeviceRejected):
    status = Status.STATE


class VersionMismatch(DeviceRejected):
    status = Status.VERSION


class NoSession(DeviceRejected):
    status = Status.NO_SESSION


class Unsupported(DeviceRejected):
    status = Status.UNSUPPORTED


class EmergencyStopped(DeviceRejected):
    """START, ARM or FIRE while the board's emergency stop is latched (until CLEAR)."""

    status = Status.ESTOP


REJECTIONS = {cls.status: cls for cls in (
    ChecksumRejected, FramingRejected, UnknownCommand, BadLength, OutOfRange, NotArmed, Busy,
    BadState, VersionMismatch, NoSession, Unsupported, EmergencyStopped)}

_MEANING = {
    Status.CRC: "bad checksum",
    Status.FRAMING: "bad framing",
    Status.UNKNOWN_COMMAND: "unknown command",
    Status.LENGTH: "wrong body length",
    Status.RANGE: "value out of range",
    Status.NOT_ARMED: "not armed (ARM the same slot first, then FIRE within the window)",
    Status.BUSY: "busy",
    Status.STATE: "not allowed in the board's state",
    Status.VERSION: "protocol version not supported",
    Status.NO_SESSION: "no session (HELLO first)",
    Status.UNSUPPORTED: "not supported by this firmware build",
    Status.ESTOP: "the emergency stop is latched (CLEAR it first: `featherstar device clear`)",
}


def rejection(status: int, command: str, field: str | None, detail: int, hint: str = "") -> DeviceRejected:
    """The exception for an error reply."""
    try:
        st = Status(status)
    except ValueError:
        return DeviceRejected(f"board rejected {command} with unknown status {status}", command, field, detail)
    cls = REJECTIONS.get(st, DeviceRejected)
    what = _MEANING.get(st, st.name)
    where = f": {field}" if field else ""
    return cls(f"board rejected {command}: {what}{where}{(' (' + hint + ')') if hint else ''}", command, field, detail)
