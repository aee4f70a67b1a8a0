"""Frame codec: Python (featherstar.device.codec) and the firmware's C codec compiled for the host.

Properties: round trips; every single-byte corruption of a frame is rejected (exhaustively for
a few frames, by hypothesis for many) and the next frame still gets through; random garbage
never crashes either parser; both parsers agree byte for byte. Hypothesis runs derandomized
(a fixed seed), so every run checks the same cases.
"""

from __future__ import annotations

import binascii
import ctypes
import random
import subprocess

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from device_boards import CODEC_FUZZ, CODEC_LIB
from featherstar.device import codec

SPECIALS = [codec.START, codec.END, codec.ESC, 0x5D, 0x5E, 0x5F, 0x00, 0xFF]
#: bytes biased towards the framing bytes, where the bugs would be.
byte_values = st.one_of(st.sampled_from(SPECIALS), st.integers(0, 255))
data_blocks = st.lists(byte_values, min_size=codec.MIN_DATA, max_size=codec.MAX_DATA).map(bytes)
NEXT = bytes([0x11, 0x22, 0x33, 0x44])


# ---- Python codec ------------------------------------------------------------------------
def test_crc_check_value():
    # The CRC-16/CCITT-FALSE check value from the CRC catalogue (reveng.sourceforge.io): 0x29B1.
    assert codec.crc16(b"123456789") == 0x29B1


def test_known_frame_bytes():
    # Worked by hand: flush END, START, len 02, data 01 7E (7E escaped as 7D 5E), CRC-16/CCITT-FALSE
    # of 02 01 7E = 0x0E94 (by the crc16 checked above) sent low byte first, END.
    assert codec.crc16(bytes([2, 1, 0x7E])) == 0x0E94
    frame = codec.encode(bytes([1, 0x7E]))
    assert frame == bytes.fromhex("7f 7e 02 01 7d 5e 94 0e 7f")
    assert codec.decode_all(frame) == ([bytes([1, 0x7E])], 0)


def test_encode_rejects_bad_sizes():
    with pytest.raises(ValueError, match="2..48 bytes, got 1"):
        codec.encode(b"\x01")
    with pytest.raises(ValueError, match="got 49"):
        codec.encode(bytes(49))


@settings(derandomize=True)
@given(st.lists(data_blocks, min_size=1, max_size=5))
def test_round_trip(blocks):
    wire = b"".join(codec.encode(b) for b in blocks)
    frames, errors = codec.decode_all(wire)
    assert frames == blocks and errors == 0


def corrupted_results(decode, data: bytes):
    """For every byte of the frame after the flush byte and every other value: what decodes."""
    frame = codec.encode(data)
    for pos in range(1, len(frame)):
        for v in range(256):
            if v == frame[pos]:
                continue
            bad = frame[:pos] + bytes([v]) + frame[pos + 1:]
            yield pos, v, decode(bad + codec.encode(NEXT))


def py_decode(wire: bytes) -> list[bytes]:
    return codec.decode_all(wire)[0]


@pytest.mark.parametrize("data", [b"\x01\x02", bytes([3, 0x12, 0x7E, 0x7F, 0x7D, 0x5E]), bytes(range(40, 88))])
def test_every_single_byte_corruption_rejected_exhaustive(data):
    for pos, v, frames in corrupted_results(py_decode, data):
        assert frames == [NEXT], f"byte {pos} -> 0x{v:02x} gave {frames}"


def overlong_frames() -> list[bytes]:
    """Frames one content byte too long for the 51-byte buffer, and far too long (with and
    without a length byte that claims a valid size): each must be rejected, nothing after lost."""
    good = codec.encode(bytes(range(1, codec.MAX_DATA + 1)))      # the longest valid frame
    assert len(good) == 2 + codec.MAX_CONTENT + 1                  # (no byte needed escaping)
    one_more = good[:-1] + b"\x01" + good[-1:]                      # 52 content bytes
    long_ = bytes([codec.END, codec.START]) + bytes(range(1, 121)) * 3 + bytes([codec.END])
    claims_4 = bytes([codec.END, codec.START, 4]) + bytes(200) + bytes([codec.END])
    escaped = (bytes([codec.END, codec.START]) + bytes([codec.ESC, codec.START ^ codec.ESC_XOR]) * 100
               + bytes([codec.END]))
    return [one_more, long_, claims_4, escaped]


def test_overlong_frames_rejected():
    for wire in overlong_frames():
        frames, errors = codec.decode_all(wire + codec.encode(NEXT))
        assert frames == [NEXT] and errors == 1, wire.hex()
    assert codec.decode_all(codec.encode(bytes(codec.MAX_DATA)))[0] == [bytes(codec.MAX_DATA)]


@settings(max_examples=300, suppress_health_check=[HealthCheck.too_slow], derandomize=True)
@given(data_blocks, st.data())
def test_single_byte_corruption_rejected(data, draw):
    frame = codec.encode(data)
    pos = draw.draw(st.integers(1, len(frame) - 1))
    v = draw.draw(st.integers(0, 255).filter(lambda x: x != frame[pos]))
    bad = frame[:pos] + bytes([v]) + frame[pos + 1:]
    assert py_decode(bad + codec.encode(NEXT)) == [NEXT]


@settings(max_examples=300, derandomize=True)
@given(st.lists(byte_values, max_size=400).map(bytes))
def test_garbage_never_crashes(garbage):
    frames, _ = codec.decode_all(garbage)
    assert all(codec.MIN_DATA <= len(f) <= codec.MAX_DATA for f in frames)
    # and the decoder recovers: a good frame after any garbage gets through
    assert codec.decode_all(garbage + codec.encode(NEXT))[0][-1] == NEXT


# ---- The firmware's C codec, compiled for the host --------------------------------------------
@pytest.fixture(scope="module")
def c_codec(firmware_build):
    lib = ctypes.CDLL(str(CODEC_LIB))
    lib.fs_encode.restype = ctypes.c_size_t
    lib.fs_encode.argtypes = [ctypes.c_char_p, ctypes.c_size_t, ctypes.c_char_p]
    lib.fs_decode_stream.restype = ctypes.c_int
    lib.fs_decode_stream.argtypes = [ctypes.c_char_p, ctypes.c_size_t, ctypes.c_char_p, ctypes.c_size_t,
                                     ctypes.POINTER(ctypes.c_int), ctypes.c_int, ctypes.POINTER(ctypes.c_int)]
    lib.fs_crc16.restype = ctypes.c_uint16
    lib.fs_crc16.argtypes = [ctypes.c_char_p, ctypes.c_size_t]

    class C:
        @staticmethod
        def crc16(b: bytes) -> int:
            return lib.fs_crc16(b, len(b))

        @staticmethod
        def encode(b: bytes) -> bytes:
            out = ctypes.create_string_buffer(2 * codec.MAX_CONTENT + 3)
            n = lib.fs_encode(b, len(b), out)
            return out.raw[:n]

        @staticmethod
        def decode(wire: bytes) -> tuple[list[bytes], int]:
            out = ctypes.create_string_buffer(len(wire) + 1)
            lengths = (ctypes.c_int * 256)()
            errors = ctypes.c_int()
            n = lib.fs_decode_stream(wire, len(wire), out, len(out), lengths, 256, ctypes.byref(errors))
            frames, off = [], 0
            for i in range(n):
                frames.append(out.raw[off:off + lengths[i]])
                off += lengths[i]
            return frames, errors.value

    return C


def test_c_crc_equals_the_standard_librarys_on_random_frames(c_codec):
    # The host's CRC is binascii.crc_hqx(data, 0xFFFF); the firmware keeps its own C loop. Both
    # over 2,000 random frame contents ([len][data], 3..49 bytes) and 200 longer random strings.
    rng = random.Random(15)
    for i in range(2200):
        n = rng.randint(codec.MIN_DATA, codec.MAX_DATA) if i < 2000 else rng.randint(0, 4096)
        content = (bytes([n]) if i < 2000 else b"") + bytes(rng.getrandbits(8) for _ in range(n))
        assert c_codec.crc16(content) == binascii.crc_hqx(content, 0xFFFF) == codec.crc16(content), content.hex()


def test_c_crc_and_encode_match_python(c_codec):
    assert c_codec.crc16(b"123456789") == 0x29B1
    assert c_codec.encode(b"\x01") == b""  # too short: refused


@settings(derandomize=True)
@given(data_blocks)
def test_c_encode_equals_python(c_codec, data):
    assert c_codec.encode(data) == codec.encode(data)


@settings(max_examples=300, derandomize=True)
@given(st.lists(st.one_of(data_blocks.map(codec.encode), st.lists(byte_values, max_size=60).map(bytes)),
                max_size=6).map(b"".join))
def test_c_and_python_decoders_agree(c_codec, wire):
    assert c_codec.decode(wire) == codec.decode_all(wire)


@pytest.mark.parametrize("data", [b"\x01\x02", bytes([3, 0x12, 0x7E, 0x7F, 0x7D, 0x5E]), bytes(range(40, 88))])
def test_c_every_single_byte_corruption_rejected_exhaustive(c_codec, data):
    for pos, v, frames in corrupted_results(lambda w: c_codec.decode(w)[0], data):
        assert frames == [NEXT], f"byte {pos} -> 0x{v:02x} gave {frames}"


def test_c_overlong_frames_rejected(c_codec):
    for wire in overlong_frames():
        assert c_codec.decode(wire + codec.encode(NEXT)) == ([NEXT], 1), wire.hex()


def test_c_codec_fuzz_under_sanitizers(firmware_build):
    # AddressSanitizer + UBSan build: 300 random garbage buffers, 300 random frames with every
    # single-byte corruption each and 300 frames longer than the buffer (hil/codec_fuzz.cpp);
    # seed fixed.
    r = subprocess.run([str(CODEC_FUZZ), "6", "300"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    fields = r.stdout.split()
    counts = dict(zip(fields[::2], map(int, fields[1::2])))
    assert counts["accepted_corrupt"] == 0 and counts["lost_next"] == 0
    assert counts["corruptions"] > 1_000_000 and counts["overlong"] == 300
