"""Intel HEX written for the tests, independently of featherstar.device.hexfile: records by hand
(``:LLAAAATT<data>CC``, CC the two's complement of the byte sum, as the Intel spec defines), and a
firmware-like image with a build marker like the one firmware/featherstar/build_marker.cpp writes."""

from __future__ import annotations

from featherstar.device import limits as L


def record(kind: int, offset: int, data: bytes = b"") -> str:
    """One record line (no line end): type ``kind`` at ``offset`` holding ``data``."""
    body = bytes([len(data), offset >> 8 & 0xFF, offset & 0xFF, kind]) + data
    return ":" + (body + bytes([-sum(body) & 0xFF])).hex().upper()


def intel_hex(chunks: list[tuple[int, bytes]], per_record: int = 16, end: bool = True) -> str:
    """The text of an Intel HEX file writing each (address, data) of ``chunks``, ``per_record``
    bytes a record, with a type 04 record wherever the upper 16 address bits change."""
    lines, upper = [], 0
    for address, data in chunks:
        i = 0
        while i < len(data):
            a = address + i
            n = min(per_record, len(data) - i, 0x10000 - (a & 0xFFFF))  # never across 64 KiB
            if a >> 16 != upper:
                upper = a >> 16
                lines.append(record(4, 0, upper.to_bytes(2, "big")))
            lines.append(record(0, a & 0xFFFF, data[i:i + n]))
            i += n
    if end:
        lines.append(record(1, 0))
    return "\n".join(lines) + "\n"


def marker(kind: str = "robot", proto: tuple[int, int] = (L.PROTO_MAJOR, L.PROTO_MINOR),
           fw: tuple[int, int, int] = (L.FW_MAJOR, L.FW_MINOR, L.FW_PATCH)) -> bytes:
    """A build marker, its NUL included."""
    return (f"FEATHERSTAR-FW kind={kind} proto={proto[0]}.{proto[1]} fw={fw[0]}.{fw[1]}.{fw[2]}".encode()
            + b"\0")


def firmware_hex(kind: str = "robot", mark: bytes | None = None, size: int = 4096) -> str:
    """A ``size``-byte image (a vector-table-like start, filler, the marker at 0x86 as in our builds)."""
    body = bytearray((i * 37 + 11) & 0xFF for i in range(size))
    m = marker(kind) if mark is None else mark
    body[0x86:0x86 + len(m)] = m
    return intel_hex([(0, bytes(body))])
