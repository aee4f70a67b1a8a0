"""Frame codec of the featherstar serial protocol (firmware/PROTOCOL.md, "Framing").

A frame on the wire is ``END START stuff([len][data][crc lo][crc hi]) END`` (the leading END
flushes a receiver left inside a broken frame; an idle receiver ignores it) with START 0x7E, END 0x7F,
ESC 0x7D; a content byte equal to one of them goes as ``ESC, byte ^ 0x20``. The CRC is
CRC-16/CCITT-FALSE over ``[len][data]``; 2 <= len <= 48. The same codec is written in C for the
firmware (firmware/featherstar/fs_codec.cpp); the tests run both over the same cases.
"""

from __future__ import annotations

import binascii

from featherstar.device.limits import END, ESC, ESC_XOR, MAX_DATA, MIN_DATA, START

SPECIAL = (START, END, ESC)
MAX_CONTENT = MAX_DATA + 3

#: Results of :meth:`FrameDecoder.feed_byte` other than a data block.
ERR_FRAMING = -1
ERR_CRC = -2


def crc16(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final XOR) of ``data``,
    continuing from ``crc``; crc16(b"123456789") = 0x29B1. The standard library's CRC-CCITT
    (``binascii.crc_hqx``) is this CRC given the initial value; the firmware has its own C loop
    (fs_crc16), and the tests check the two agree."""
    return binascii.crc_hqx(data, crc)


def encode(data: bytes) -> bytes:
    """Wire bytes of one frame carrying ``data`` (2..48 bytes)."""
    data = bytes(data)
    if not MIN_DATA <= len(data) <= MAX_DATA:
        raise ValueError(f"frame data must be {MIN_DATA}..{MAX_DATA} bytes, got {len(data)}")
    content = bytes([len(data)]) + data
    crc = crc16(content)
    content += bytes([crc & 0xFF, crc >> 8])
    out = bytearray([END, START])
    for b in content:
        if b in SPECIAL:
            out += bytes([ESC, b ^ ESC_XOR])
        else:
            out.append(b)
    out.append(END)
    return bytes(out)


class FrameDecoder:
    """Streaming decoder: feed bytes, get complete data blocks; the same state machine as the C one.

    After a START inside a frame it drops bytes up to the next END, so a corrupted frame cannot
    leave a valid-looking remainder. ``errors`` counts rejected frames.
    """

    _IDLE, _FRAME, _ESC, _DISCARD = range(4)

    def __init__(self) -> None:
        self.state = self._IDLE
        self.buf = bytearray()
        self.errors = 0

    def feed_byte(self, b: int) -> bytes | int | None:
        """One byte in; returns a data block (bytes), ERR_FRAMING / ERR_CRC, or None."""
        st = self.state
        if st == self._IDLE:
            if b == START:
                self.state = self._FRAME
                self.buf.clear()
            return None
        if st == self._FRAME:
            if b == END:
                return self._finish()
            if b == START:
                return self._error(self._DISCARD)
            if b == ESC:
                self.state = self._ESC
                return None
            return self._append(b)
        if st == self._ESC:
            v = b ^ ESC_XOR
            if v in SPECIAL:
                self.state = self._FRAME
                return self._append(v)
            return self._error(self._IDLE if b == END else self._DISCARD)
        if b == END:  # discarding
            self.state = self._IDLE
        return None

    def feed(self, data: bytes) -> list[bytes | int]:
        """Feed several bytes; returns the data blocks and error codes in order."""
        out = []
        for b in data:
            r = self.feed_byte(b)
            if r is not None:
                out.append(r)
        return out

    def _append(self, b: int):
        if len(self.buf) >= MAX_CONTENT:
            return self._error(self._DISCARD)
        self.buf.append(b)
        return None

    def _error(self, state: int, code: int = ERR_FRAMING) -> int:
        self.state = state
        self.buf.clear()
        self.errors += 1
        return code

    def _finish(self):
        self.state = self._IDLE
        buf = bytes(self.buf)
        self.buf.clear()
        if len(buf) < 3:
            return self._error(self._IDLE)
        n = buf[0]
        if not MIN_DATA <= n <= MAX_DATA or len(buf) != n + 3:
            return self._error(self._IDLE)
        if crc16(buf[: n + 1]) != buf[n + 1] | (buf[n + 2] << 8):
            return self._error(self._IDLE, ERR_CRC)
        return buf[1 : n + 1]


def decode_all(data: bytes) -> tuple[list[bytes], int]:
    """Decode a whole byte string: (valid data blocks, number of rejected frames)."""
    dec = FrameDecoder()
    frames = [r for r in dec.feed(data) if isinstance(r, bytes)]
    return frames, dec.errors
