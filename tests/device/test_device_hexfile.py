"""The Intel HEX reader (featherstar.device.hexfile): records from the format's own examples, the
test's independent writer (hex_records) read back, and each way a file can be broken named by
its line."""

from __future__ import annotations

import pytest

from featherstar.device import hexfile
from featherstar.device.hexfile import HexError, parse
from hex_records import intel_hex, record

EOF = ":00000001FF"  # the end record every Intel HEX file closes with (Intel's spec, rev. A)


def test_a_data_record_from_the_format_description():
    # Wikipedia's "Intel HEX" example record: 16 bytes at 0x0100, checksum 0x40
    image = parse(":10010000214601360121470136007EFE09D2190140\n" + EOF + "\n")
    assert image.chunks == ((0x0100, bytes.fromhex("214601360121470136007EFE09D21901")),)
    assert (image.start, image.end, image.size, image.entry) == (0x0100, 0x0110, 16, None)


def test_extended_segment_and_linear_addresses_and_start_records():
    # Wikipedia's examples: 02 with 0x1200 -> base 0x12000; 04 with 0x0800 -> base 0x08000000;
    # 03 CS:IP = 0000:3800; 05 EIP = 0x000000CD
    text = "\n".join([":020000021200EA", record(0, 0x10, b"\x01\x02"), ":020000040800F2", record(0, 0x20, b"\x03"),
                      ":0400000300003800C1", EOF]) + "\n"
    image = parse(text)
    assert image.chunks == ((0x12010, b"\x01\x02"), (0x08000020, b"\x03"))
    assert image.entry == 0x3800
    assert parse(":04000005000000CD2A\n" + EOF).entry == 0xCD


def test_a_segment_record_wraps_within_its_64k():
    """Type 02 addresses wrap in the segment: 2 bytes at offset 0xFFFF of segment 0x1000 land at
    0x1FFFF and 0x10000 (Intel's spec: SBA + ((DRLO + DRI) MOD 64K))."""
    image = parse("\n".join([record(2, 0, b"\x10\x00"), record(0, 0xFFFF, b"\xAA\xBB"), EOF]))
    assert image.chunks == ((0x10000, b"\xBB"), (0x1FFFF, b"\xAA"))


def test_the_writer_of_the_tests_reads_back():
    data = bytes(range(256)) * 3
    chunks = [(0x0000, data[:100]), (0x0200, data), (0x1FFF0, data[:40])]  # the last crosses 64 KiB
    text = intel_hex(chunks, per_record=32)
    assert ":020000040001F9" in text  # the type 04 record for 0x10000
    image = parse(text)
    assert image.chunks == tuple(chunks) and image.size == 100 + 768 + 40
    assert image.find(bytes([5, 6, 7])) == [5, 0x0200 + 5, 0x0200 + 256 + 5, 0x0200 + 512 + 5, 0x1FFF0 + 5]
    assert image.run_from(0x0200 + 760, 100) == data[760:] and image.run_from(0x150, 4) == b""
    # consecutive records are one run; CR LF line ends and blank lines are accepted
    assert parse(intel_hex([(0, data)], per_record=7).replace("\n", "\r\n\r\n")).chunks == ((0, data),)


@pytest.mark.parametrize("text, needle", [
    (b"", "the file is empty"),
    (b" \n\n", "only white space"),
    (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", "line 1 does not start with ':'"),
    (b"hello\n", "line 1 does not start with ':'"),
    (b":0000000\xff1FF\n", "line 1 holds a character that is not a hex digit"),
    (b":00 000001FF\n", "not a hex digit"),
    (b":00000001F\n", "odd number of hex digits"),
    (b":000001\n", "too short for a record"),
    (b":0300000001FC\n" + EOF.encode(), "says 3 data bytes but holds 1"),
    (b":00000001FE\n", "checksum wrong on line 1 (0xFE, the record's bytes give 0xFF)"),
    (record(6, 0).encode(), "record type 0x06"),
    (record(1, 0, b"\x00").encode(), "type 01 record holds 0 data bytes, not 1"),
    (record(4, 0, b"\x00\x00\x01").encode(), "type 04 record holds 2 data bytes, not 3"),
    (record(5, 0, b"\x00").encode(), "type 05 record holds 4 data bytes, not 1"),
    ((EOF + "\n" + record(0, 0, b"\x01")).encode(), "line 2 comes after the end record (line 1)"),
    (record(0, 0, b"\x01").encode(), "no end record"),
    ("\n".join([record(0, 0, b"\x01\x02\x03"), record(0, 2, b"\x04"), EOF]).encode(),
     "lines 1 and 2 both write address 0x0002"),
])
def test_broken_hex_is_named(text, needle):
    with pytest.raises(HexError) as exc:
        parse(text)
    assert needle in str(exc.value)


def test_the_line_of_a_bad_checksum_is_named():
    lines = intel_hex([(0, bytes(range(160)))]).splitlines()
    lines[6] = lines[6][:-2] + ("00" if lines[6][-2:] != "00" else "01")
    with pytest.raises(HexError, match="checksum wrong on line 7 "):
        parse("\n".join(lines))


def test_read_names_the_file_and_refuses_a_huge_one(tmp_path):
    f = tmp_path / "x.hex"
    f.write_bytes(b"\x7fELF\x02\x01")
    with pytest.raises(HexError, match=f"^{f} is not Intel HEX: line 1 does not start with ':'"):
        hexfile.read(f)
    with open(f, "wb") as fh:
        fh.truncate(hexfile.MAX_FILE_BYTES + 1)  # sparse: nothing written
    with pytest.raises(HexError, match="more than"):
        hexfile.read(f)
