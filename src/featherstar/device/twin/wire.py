"""The board's end of the serial link: frames in and out, replies, the repeat cache, error counts.

As the firmware: only the reply to the last request is cached, and a repeat of that request (same
seq and cmd, seq != 0, not HELLO) is answered from the cache without running it again.
"""

from __future__ import annotations

from typing import Iterator

from featherstar.device import codec
from featherstar.device import protocol as P


class Wire:
    """Frame decoder, outgoing bytes and the counters STATUS reports (``bad_frames``, ``last_error``)."""

    def __init__(self) -> None:
        self.rx = codec.FrameDecoder()
        self.last_seq = 0
        self.last_cmd = 0
        self.last_reply = b""
        self.bad_frames = 0
        self.last_error = 0
        self._out = bytearray()

    def requests(self, data: bytes) -> Iterator[bytes]:
        """The data blocks of the frames completed by host bytes ``data``; an undecodable frame is
        counted and answered with an unsolicited ERROR."""
        for r in self.rx.feed(data):
            if isinstance(r, int):
                self.bad_frames = (self.bad_frames + 1) & 0xFFFF
                self.last_error = P.Status.CRC if r == codec.ERR_CRC else P.Status.FRAMING
                self.send_unsolicited(P.Msg.ERROR, self.last_error, b"")
            else:
                yield r

    def accept(self, seq: int, cmd: int) -> bool:
        """False for a repeat of the last request (its cached reply is resent); else True and
        (seq, cmd) becomes the last request."""
        if cmd != P.Cmd.HELLO and seq != 0 and seq == self.last_seq and cmd == self.last_cmd:
            if self.last_reply:
                self._send(self.last_reply)
            return False
        self.last_seq, self.last_cmd = seq, cmd
        return True

    def reply(self, seq: int, cmd: int, status: int, body: bytes = b"") -> None:
        """Send a reply; cache it for a repeat only if it answers the last request."""
        data = bytes([seq, cmd | P.REPLY_BIT, status]) + body
        if (seq, cmd) == (self.last_seq, self.last_cmd):
            self.last_reply = data
        if status != P.Status.OK:
            self.last_error = status
        self._send(data)

    def send_unsolicited(self, type_: int, status: int, body: bytes) -> None:
        self._send(bytes([0, type_, status]) + body)

    def event(self, code: P.Event, arg: int) -> None:
        self.send_unsolicited(P.Msg.EVENT, P.Status.OK, bytes([code, arg]))

    def take(self) -> bytes:
        """The wire bytes sent since the last call."""
        out, self._out = bytes(self._out), bytearray()
        return out

    def _send(self, data: bytes) -> None:
        self._out += codec.encode(data)
