"""What the console refuses, and why, in the operator's words: a page's request the host refuses
before sending anything (``Refused``), and a board's refusal (``board_reason``)."""

from __future__ import annotations

from featherstar.device.errors import BadState, Busy, DeviceRejected, NotArmed, OutOfRange

#: What a FIRE / ARM refused by the board means, in the operator's words.
BOARD_REASONS = {NotArmed: "not armed", BadState: "slot already detached",
                 Busy: "busy (a solenoid pulse or its cool-down is under way)"}


class Refused(ValueError):
    """The host refused a page's request before sending anything (the reason is the message)."""


def board_reason(exc: DeviceRejected) -> str:
    for cls, words in BOARD_REASONS.items():
        if isinstance(exc, cls):
            return words
    if isinstance(exc, OutOfRange):
        return f"value out of range{': ' + exc.field if exc.field else ''}"
    return str(exc)
