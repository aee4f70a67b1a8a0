"""A small Intel HEX reader: what ``avr-objcopy -O ihex`` writes and avrdude's ``:i`` reads.

Each line is one record, ``:LLAAAATT<data>CC`` in hex digits: LL data bytes at offset AAAA, of
type TT, and a checksum CC that makes the record's bytes sum to 0 modulo 256. The types (Intel,
"Hexadecimal Object File Format Specification", rev. A, 1988):

- 00 data: LL bytes at the base address plus AAAA;
- 01 end of file: no data; the last record;
- 02 extended segment address: the base becomes the 2-byte data times 16, and a data record's
  address wraps within that base's 64 KiB (base + (AAAA + i) mod 64 KiB);
- 03 start segment address (CS:IP, 4 bytes) and 05 start linear address (4 bytes): where a CPU
  would start; kept as :attr:`HexImage.entry`, nothing is written;
- 04 extended linear address: the base becomes the 2-byte data times 65536.

:func:`parse` checks all of it and raises :class:`HexError` naming the line and what is wrong;
:func:`read` reads a file first (refusing one too large to be the hex of a small flash).
Blank lines are skipped and CR LF line ends accepted; a byte written twice is refused.
"""

from __future__ import annotations

import dataclasses
import os
import re
from pathlib import Path

#: the largest file :func:`read` reads [bytes]: a 32 KiB flash in 16-byte records is about
#: 90 KB of hex, in 1-byte records about 420 KB
MAX_FILE_BYTES = 4 * 1024 * 1024

DATA, END, SEGMENT_BASE, SEGMENT_START, LINEAR_BASE, LINEAR_START = range(6)
_DATA_LEN = {END: 0, SEGMENT_BASE: 2, SEGMENT_START: 4, LINEAR_BASE: 2, LINEAR_START: 4}
_HEX_DIGITS = re.compile(rb"[0-9A-Fa-f]*")


class HexError(ValueError):
    """The text is not valid Intel HEX; the message says where (``line N ...``) and what."""


@dataclasses.dataclass(frozen=True)
class HexImage:
    """The bytes an Intel HEX file writes.

    ``chunks``: (address, data) runs of consecutive bytes, sorted by address, none touching
    another; ``entry``: the start address of a type 03 (CS*16 + IP) or 05 record, None without."""

    chunks: tuple[tuple[int, bytes], ...]
    entry: int | None = None

    @property
    def start(self) -> int:
        """The lowest address written (0 for an image with no data)."""
        return self.chunks[0][0] if self.chunks else 0

    @property
    def end(self) -> int:
        """One past the highest address written (0 for an image with no data)."""
        return self.chunks[-1][0] + len(self.chunks[-1][1]) if self.chunks else 0

    @property
    def size(self) -> int:
        """The number of bytes written."""
        return sum(len(d) for _, d in self.chunks)

    def run_from(self, address: int, limit: int) -> bytes:
        """Up to ``limit`` consecutive bytes written from ``address`` on (empty where none is)."""
        for start, data in self.chunks:
            if start <= address < start + len(data):
                return data[address - start:address - start + limit]
        return b""

    def find(self, needle: bytes) -> list[int]:
        """The addresses at which ``needle`` starts, in order (within a run of consecutive bytes)."""
        hits = []
        for address, data in self.chunks:
            i = data.find(needle)
            while i >= 0:
                hits.append(address + i)
                i = data.find(needle, i + 1)
        return hits


def _record(line: bytes, n: int) -> tuple[int, int, bytes]:
    """(type, offset, data) of the record ``line`` (line ``n``), its syntax and checksum checked."""
    if not line.startswith(b":"):
        raise HexError(f"line {n} does not start with ':' (it starts {line[:8]!r})")
    digits = line[1:]
    if not _HEX_DIGITS.fullmatch(digits):
        raise HexError(f"line {n} holds a character that is not a hex digit")
    if len(digits) % 2:
        raise HexError(f"line {n} has an odd number of hex digits")
    raw = bytes.fromhex(digits.decode("ascii"))
    if len(raw) < 5:
        raise HexError(f"line {n} is too short for a record ({len(raw)} bytes, at least 5)")
    count, offset, kind, data = raw[0], int.from_bytes(raw[1:3], "big"), raw[3], raw[4:-1]
    if len(data) != count:
        raise HexError(f"line {n} says {count} data bytes but holds {len(data)}")
    if sum(raw) % 256:
        raise HexError(f"checksum wrong on line {n} (0x{raw[-1]:02X}, the record's bytes give "
                       f"0x{-sum(raw[:-1]) % 256:02X})")
    if kind > LINEAR_START:
        raise HexError(f"line {n} has record type 0x{kind:02X}, not one of 00-05")
    if kind in _DATA_LEN and count != _DATA_LEN[kind]:
        raise HexError(f"line {n}: a type 0{kind} record holds {_DATA_LEN[kind]} data bytes, not {count}")
    return kind, offset, data


def parse(text: bytes | str) -> HexImage:
    """The image the Intel HEX ``text`` writes; HexError naming the first thing wrong with it."""
    raw = text.encode("latin-1") if isinstance(text, str) else text
    if not raw.strip():
        raise HexError("the file is empty" if not raw else "the file holds only white space")
    runs: list[tuple[int, bytes, int]] = []  # (address, data, line)
    base, segmented, entry, end_line = 0, False, None, 0
    for n, line in enumerate(raw.split(b"\n"), start=1):
        line = line.strip()
        if not line:
            continue
        if end_line:
            raise HexError(f"line {n} comes after the end record (line {end_line})")
        kind, offset, data = _record(line, n)
        if kind == DATA and data:
            if segmented and offset + len(data) > 0x10000:  # wraps within the segment
                cut = 0x10000 - offset
                runs += [(base + offset, data[:cut], n), (base, data[cut:], n)]
            else:
                runs.append(((base + offset) % 2**32, data, n))
        elif kind == END:
            end_line = n
        elif kind in (SEGMENT_BASE, LINEAR_BASE):
            segmented = kind == SEGMENT_BASE
            base = int.from_bytes(data, "big") * (16 if segmented else 0x10000)
        elif kind == SEGMENT_START:
            entry = int.from_bytes(data[:2], "big") * 16 + int.from_bytes(data[2:], "big")
        elif kind == LINEAR_START:
            entry = int.from_bytes(data, "big")
    if not end_line:
        raise HexError("no end record (type 01): the file may be cut short")
    return HexImage(_merge(runs), entry)


def _merge(runs: list[tuple[int, bytes, int]]) -> tuple[tuple[int, bytes], ...]:
    """Sorted, joined runs; HexError when two records write the same byte."""
    chunks: list[tuple[int, bytearray]] = []
    last_line = 0
    for address, data, n in sorted(runs):
        if chunks:
            prev_address, prev = chunks[-1]
            prev_end = prev_address + len(prev)
            if address < prev_end:
                first, second = sorted((n, last_line))
                raise HexError(f"lines {first} and {second} both write address 0x{address:04X}")
            if address == prev_end:
                prev += data
                last_line = n
                continue
        chunks.append((address, bytearray(data)))
        last_line = n
    return tuple((a, bytes(d)) for a, d in chunks)


def read(path: str | Path) -> HexImage:
    """The image of the Intel HEX file ``path``: OSError when it cannot be read, HexError (which
    names the file) when it is not Intel HEX or is larger than :data:`MAX_FILE_BYTES`."""
    size = os.path.getsize(path)
    if size > MAX_FILE_BYTES:
        raise HexError(f"{path} is not the Intel HEX of a small flash: {size} bytes, more than {MAX_FILE_BYTES}")
    try:
        return parse(Path(path).read_bytes())
    except HexError as exc:
        raise HexError(f"{path} is not Intel HEX: {exc}") from None
