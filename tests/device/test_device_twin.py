"""The sim:// twin as a port: its URL options are checked at open, its EEPROM file is the twin's
or refused (never overwritten), detachments persist between runs, and a reader and a writer
thread may share the port."""

from __future__ import annotations

import json
import os
import sys
import threading
import time

import pytest
import serial

from featherstar.cli import main
from featherstar.device import BadState, Device, DeviceError
from featherstar.device import codec
from featherstar.device import protocol as P
from featherstar.device.errors import PortOptionError
from featherstar.device.twin.eeprom import FORMAT, VERSION
from featherstar.output import EXIT_BAD_INPUT
from featherstar.stroke import Stroke


# ---- URL options ----------------------------------------------------------------------------
@pytest.mark.parametrize("query, named", [
    ("width_mm=-40", "width_mm must be a finite number in [1, 500]"), ("width_mm=abc", "width_mm must be a number"),
    ("width_mm=nan", "width_mm"), ("length_mm=1e308", "length_mm"), ("length_mm=", "length_mm"),
    ("rig=2", "rig must be 0 (robot build) or 1 (rig build), got '2'"),
    ("speed=inf", "speed must be a finite number in (0, 100] x real time, got 'inf'"),
    ("speed=0", "speed"), ("speed=1000", "speed"), ("speed=abc", "speed"),
    ("seed=-1", "seed must be an integer"), ("seed=1.5", "seed"),
    ("noise_n=-0.1", "noise_n"), ("noise_n=inf", "noise_n"),
    ("counts_per_newton=0", "counts_per_newton"), ("counts_per_newton=-5", "counts_per_newton"),
    ("hx711=bogus", "hx711 must be 'model' or 'pattern'"),
    ("eeprom=", "eeprom must be a file path or off"), ("log=", "log must be a file path"),
    ("rig=1&rig=0", "rig given 2 times"), ("bogus=1", "unknown sim:// option 'bogus'"),
])
def test_bad_url_options_are_refused_naming_the_option(query, named):
    with pytest.raises(PortOptionError) as err:
        Device(f"sim://?{query}").open()
    assert named in str(err.value)
    assert isinstance(err.value, ValueError) and isinstance(err.value, DeviceError)


def test_cli_reports_a_bad_url_option_as_bad_input(capsys):
    assert main(["device", "info", "--port", "sim://?rig=2"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "rig must be 0" in err and "Traceback" not in err


def test_unwritable_log_is_refused(tmp_path):
    with pytest.raises(PortOptionError, match="option log: cannot open"):
        Device(f"sim://?log={tmp_path}/missing/pins.txt").open()


# ---- EEPROM file ----------------------------------------------------------------------------
def test_detachments_persist_between_runs_in_the_eeprom_file(tmp_path):
    f = tmp_path / "ee.json"
    with Device(f"sim://?eeprom={f}") as d:
        d.detach(2, 5)
    stored = json.loads(f.read_text())
    assert stored == {"format": FORMAT, "version": VERSION, "detached": 1 << 10, "detached_slots": ["2:5"],
                      "estop": False}
    with Device(f"sim://?eeprom={f}") as d:                    # a new run: the board remembers
        assert d.status().detached == ((2, 5),)
        with pytest.raises(BadState, match="slot 2:5 is already detached"):
            d.detach(2, 5)
        assert d.refit([(2, 5)]) == ()
    with Device(f"sim://?eeprom={f}") as d:
        assert d.status().detached == ()


def test_default_eeprom_is_a_fresh_board_per_process_and_off_keeps_none(tmp_path, monkeypatch):
    import os
    import subprocess
    import sys

    monkeypatch.delenv("FEATHERSTAR_TWIN_EEPROM")             # tests/conftest.py sets it off
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path))
    with Device("sim://") as d:
        d.detach(1, 6)
    with Device("sim://") as d:                                # a reopen (a reset) keeps it
        assert d.status().detached == ((1, 6),)
    with Device("sim://?rig=1") as d:                          # the rig is another board
        assert d.status().detached == ()
    with Device("sim://?eeprom=off") as d:                     # a blank EEPROM, nothing stored
        assert d.status().detached == ()
        d.detach(1, 1)
    assert not list(tmp_path.rglob("*"))                        # no file in the user's state folder
    # a new run is a fresh board: the same detach succeeds twice, in two processes
    env = {k: v for k, v in os.environ.items() if k != "FEATHERSTAR_TWIN_EEPROM"}
    env["XDG_STATE_HOME"] = str(tmp_path)
    for _ in range(2):
        r = subprocess.run([sys.executable, "-m", "featherstar", "device", "detach", "2:4", "--port", "sim://"],
                           capture_output=True, text=True, env=env, timeout=120)
        assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("content, named", [
    (b"# my notes\nnot json at all\n", "is not a twin EEPROM file (not JSON or truncated"),
    (json.dumps({"format": FORMAT, "version": VERSION, "detached": 4}).encode()[:25], "not JSON or truncated"),
    (b"", "not JSON or truncated"),
    (b'{"detached": 3}', 'expected {"format"'),
    (b'{"format": "featherstar-twin-eeprom", "version": 1, "detached": 70000}', 'expected {"format"'),
    (b'[1, 2]', 'expected {"format"'),
    (b"\xff\xfe\x00binary", "cannot be read"),
])
def test_an_eeprom_file_that_is_not_the_twins_is_refused_and_left_alone(tmp_path, content, named):
    f = tmp_path / "ee.json"
    f.write_bytes(content)
    with pytest.raises(PortOptionError, match="not a twin EEPROM file|cannot be read") as err:
        Device(f"sim://?eeprom={f}").open()
    assert named in str(err.value) and str(f) in str(err.value)
    assert f.read_bytes() == content                           # not overwritten


def test_an_eeprom_directory_or_missing_folder_is_refused(tmp_path):
    with pytest.raises(PortOptionError, match="eeprom must be a file, got the directory"):
        Device(f"sim://?eeprom={tmp_path}").open()
    with pytest.raises(PortOptionError, match="does not exist"):
        Device(f"sim://?eeprom={tmp_path}/nope/ee.json").open()


@pytest.mark.skipif(sys.platform == "win32" or os.geteuid() == 0, reason="root writes anywhere")
def test_an_eeprom_in_a_read_only_folder_is_refused(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        with pytest.raises(PortOptionError, match="is not writable"):
            Device(f"sim://?eeprom={ro}/ee.json").open()
    finally:
        ro.chmod(0o700)


# ---- clock ----------------------------------------------------------------------------------
def test_the_twins_own_slow_work_is_off_the_boards_clock(monkeypatch):
    # The first stroke evaluation at START imports and compiles (0.4 s here, over 1 s on a loaded
    # machine): that must not count as host silence. Made 1.3 s slow here, longer than the watchdog.
    from featherstar.device.twin.settings import BoardStroke

    real, calls = BoardStroke.angle_deg, []

    def slow_first(self, t_ms):
        if not calls:
            time.sleep(1.3)
        calls.append(t_ms)
        return real(self, t_ms)

    monkeypatch.setattr(BoardStroke, "angle_deg", slow_first)
    with Device("sim://") as d:
        d.set_stroke(1, Stroke.from_deg(0.1, 0.2, 0.0))
        d.start([1])
        d.keepalive(0.5)
        st = d.status()
        off_clock = d.port.board.off_clock_s
    assert st.running and not st.watchdog_tripped and st.watchdog_trips == 0
    assert off_clock >= 1.3 - 0.01      # the sleep less the 5 ms budget (plus a real first compile, if any)


# ---- threads --------------------------------------------------------------------------------
def _request(seq: int, cmd: P.Cmd, *fields: int) -> bytes:
    return codec.encode(P.request_data(seq, cmd, *fields))


def test_a_reader_and_a_writer_thread_share_the_port():
    # pyserial's ReaderThread pattern: a writer thread sends numbered HEARTBEATs back to back while
    # a reader thread reads whatever arrives, with a rig stroke running and its samples streaming
    # at 20x real time (so the board's clock has work in every read). With the port's lock every
    # request is answered once, in order, every sample arrives once, in order, and nothing is
    # garbled; without it the two threads run the board's clock and share its output buffer at
    # once (lost, doubled or spliced bytes; seen as garbled frames and missing samples). The
    # interpreter switches threads every microsecond here to make such a race likely.
    n = 4000
    port = serial.serial_for_url("sim://?rig=1&speed=20&hx711=pattern", timeout=0.005)
    # the longest watchdog (10 s of board time, 0.5 s of wall time at 20x): a thread may wait
    setup = [_request(1, P.Cmd.HELLO, 1, 0), _request(2, P.Cmd.SET_SAFETY, 200, 500, 1000, 2000, 10000),
             _request(3, P.Cmd.SET_STROKE, 1, 100, 200, 0, 4000, 0, 0, 1),
             _request(4, P.Cmd.TELEMETRY, 1), _request(5, P.Cmd.START, 1)]
    for frame in setup:
        port.write(frame)
    replies: list[tuple[int, int, int]] = []
    samples: list[int] = []
    events: list[bytes] = []
    errors: list[BaseException] = []
    done = threading.Event()

    def writer():
        try:
            for i in range(n):
                port.write(_request(i % 250 + 6, P.Cmd.HEARTBEAT))
        except BaseException as exc:  # noqa: BLE001 (reported by the test)
            errors.append(exc)

    def reader():
        dec = codec.FrameDecoder()
        try:
            deadline = time.monotonic() + 60
            while not (done.is_set() and len(replies) >= n + len(setup)) and time.monotonic() < deadline:
                for r in dec.feed(port.read(256)):
                    if isinstance(r, int):
                        errors.append(AssertionError(f"garbled frame from the port ({r})"))
                        continue
                    msg = P.Reply.parse(r)
                    if msg.seq == 0 and msg.type == P.Msg.SAMPLE:
                        samples.append(P.parse_sample(msg.body).n)
                    elif msg.seq == 0:
                        events.append(r)
                    else:
                        replies.append((msg.seq, msg.type & 0x7F, msg.status))
        except BaseException as exc:  # noqa: BLE001
            errors.append(exc)

    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    try:
        tr, tw = threading.Thread(target=reader), threading.Thread(target=writer)
        tr.start()
        tw.start()
        tw.join(120)
        done.set()
        tr.join(120)
    finally:
        sys.setswitchinterval(old)
        port.close()
    assert not errors, errors[:3]
    assert replies[:5] == [(i + 1, c, 0) for i, c in enumerate((P.Cmd.HELLO, P.Cmd.SET_SAFETY, P.Cmd.SET_STROKE,
                                                                 P.Cmd.TELEMETRY, P.Cmd.START))]
    assert replies[5:] == [(i % 250 + 6, P.Cmd.HEARTBEAT, 0) for i in range(n)]
    assert not events, events[:3]                               # no watchdog, no error reports
    assert len(samples) > 100 and samples == list(range(samples[0], samples[0] + len(samples)))
    assert port.board.wire.bad_frames == 0
