"""A flooded link cannot starve the firmware (simavr, unpaced host writes of any size).

Before the harness pumped its pty itself, one host write of more than about 520 bytes wedged
simavr's uart_pty for good (521 of 1,022 bytes arrived, then nothing), so a flood could not be
tested. Now: one write of 2,000 back-to-back HEARTBEAT frames (16 kB, 1.4 s at 115200 baud)
while a stroke runs, then 20 kB of noise that never starts a frame. Throughout, the servo frames
keep their 20 ms period; during the valid flood the watchdog stays fed and the replies come in
order, undamaged (a board answers only as fast as its own 115200 baud lets it: a reply is longer
than a heartbeat, so the firmware's 64-byte receive buffer drops some requests, as on the Uno);
during the noise the watchdog stops the stroke 1 s after the last valid frame; afterwards the
board answers at once.
"""

from __future__ import annotations

import random
import time

import numpy as np
import pytest

from device_boards import F_CPU, ROBOT_ELF, SimavrBoard
from featherstar.device import Device
from featherstar.device import codec
from featherstar.device import protocol as P
from featherstar.device.limits import SERVO_FRAME_US, WATCHDOG_MS
from featherstar.stroke import Stroke

US = F_CPU // 1_000_000
FRAME = SERVO_FRAME_US * US
#: Frame-start latency behind another interrupt (test_device_board.FRAME_JITTER_US: 8.9 us
#: measured, 15 us allowed); a flood keeps the UART interrupt busier, not longer.
FRAME_JITTER_US = 15.0
#: Share of flooded heartbeats the board must answer. Its 115200 baud out carries as many bytes
#: as come in, but a reply (13 wire bytes) is longer than a heartbeat (8), and each request cut
#: short by the full 64-byte receive buffer is reported with an ERROR frame (8): 39 % answered
#: (788 of 2,000, with 640 ERRORs: the output link full all along) in simavr; 30 % allowed.
MIN_ANSWERED = 0.3
N_FLOOD = 2000
NOISE_BYTES = 20_000


def _read_until_quiet(port, quiet: float = 0.2, longest: float = 10.0) -> bytes:
    """What the board sends until it has been silent for ``quiet`` s (well inside its 1 s watchdog)."""
    data = b""
    end = time.monotonic() + longest
    last = time.monotonic()
    while time.monotonic() < end and time.monotonic() - last < quiet:
        chunk = port.read(65536)
        if chunk:
            data, last = data + chunk, time.monotonic()
    return data


def _read_for(port, seconds: float) -> bytes:
    data = b""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        data += port.read(65536)
    return data


@pytest.mark.hil
def test_a_flooded_link_cannot_starve_the_firmware(firmware_build, tmp_path):
    board = SimavrBoard(ROBOT_ELF, tmp_path / "pins.txt")
    try:
        with Device(board.url) as d:
            d.set_stroke(1, Stroke.from_deg(0.2, 0.2, 0.0, 40.0))
            d.start([1])
            port = d.port
            # 1. unpaced valid frames, one write
            flood = [codec.encode(P.request_data(i % 255 + 1, P.Cmd.HEARTBEAT)) for i in range(N_FLOOD)]
            port.write(b"".join(flood))
            frames, bad = codec.decode_all(_read_until_quiet(port))
            replies = [P.Reply.parse(f) for f in frames]
            hb = [r.seq for r in replies if r.type == P.Cmd.HEARTBEAT | P.REPLY_BIT and r.status == P.Status.OK]
            events = [r.body[0] for r in replies if r.seq == 0 and r.type == P.Msg.EVENT]
            st = d.status()
            errors = sum(1 for r in replies if r.seq == 0 and r.type == P.Msg.ERROR)
            assert bad == 0 and P.Event.WATCHDOG not in events
            assert st.running and st.watchdog_trips == 0
            assert len(hb) >= MIN_ANSWERED * N_FLOOD, len(hb)
            # in order: the answered seqs are a subsequence of 1..255 repeating
            pos = np.cumsum(np.mod(np.diff([0] + hb), 255))
            assert np.all(np.diff(pos) > 0)
            # 2. noise that never starts a frame (no START byte): not a valid frame for 1.7 s
            rng = random.Random(15)
            last_valid = codec.encode(P.request_data(d._next_seq(), P.Cmd.HEARTBEAT))
            port.write(last_valid)
            port.write(bytes(b if b != codec.START else 0x55 for b in rng.randbytes(NOISE_BYTES)))
            data = _read_for(port, NOISE_BYTES / 11520 + 0.5)
            replies = [P.Reply.parse(f) for f in codec.decode_all(data)[0]]
            assert [r.body[0] for r in replies if r.seq == 0 and r.type == P.Msg.EVENT] == [P.Event.WATCHDOG]
            # 3. the board answers at once
            t0 = time.monotonic()
            st = d.status()
            answer_s = time.monotonic() - t0
            assert not st.running and st.watchdog_trips == 1 and st.watchdog_tripped
    finally:
        board.close()
    log = board.log()
    rises = np.array([r for r, _ in log.pulses("B1")])
    widths = np.array([w for _, w in log.pulses("B1")]) / US
    # every servo frame came on time through both floods
    assert np.all(np.abs(np.diff(rises) - FRAME) <= FRAME_JITTER_US * US), np.max(np.abs(np.diff(rises) - FRAME)) / US
    # the watchdog: the stroke (non-neutral pulses) ends within a frame of 1 s after the last valid frame
    trip = log.arrival(last_valid) + WATCHDOG_MS * 1000 * US
    moving = rises[np.abs(widths - 1500) > 2]
    assert trip - 2 * FRAME <= moving[-1] <= trip + FRAME, (moving[-1] - trip) / US / 1000
    assert np.all(np.abs(widths[rises > trip + FRAME] - 1500) <= 1)
    print(f"flood: {len(hb)}/{N_FLOOD} heartbeats answered in order ({errors} frames cut by the full receive "
          f"buffer reported as errors); noise: watchdog stopped the stroke "
          f"{(moving[-1] - log.arrival(last_valid)) / US / 1000:.1f} ms after the last valid frame (last moving "
          f"pulse); STATUS answered {answer_s * 1000:.0f} ms after the noise; frame period "
          f"{np.max(np.abs(np.diff(rises) - FRAME)) / US:.1f} us off at most over {len(rises)} frames")
