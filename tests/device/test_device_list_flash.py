"""``featherstar device list`` (ports with the Uno's USB ids marked) and ``device flash`` (avrdude
with the Uno bootloader's settings, then HELLO).

The port list is pyserial's, replaced here by a fixed list (a CI machine has no board); avrdude is
a fake script on PATH that checks its command line exactly and records it, so a wrong flag, baud
or hex fails the test. The HELLO after flashing talks to the sim:// twin (the port name passed on
to the driver is redirected) and, marked ``hil``, to the firmware in simavr through its pty with no
redirection at all. The hex is checked before avrdude runs (Intel HEX, within the application
flash, our build marker of the build asked for): files written by ``hex_records`` and the real
builds of ``make -C firmware``.
"""

from __future__ import annotations

import contextlib
import io
import json
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

from featherstar import cli
from featherstar.device import driver, flash
from featherstar.device import limits as L
from hex_records import firmware_hex, intel_hex, marker

FAKE_PORTS = [
    SimpleNamespace(device="/dev/ttyS0", description="n/a", hwid="n/a", vid=None, pid=None, serial_number=None,
                    manufacturer=None),
    SimpleNamespace(device="/dev/ttyUSB0", description="USB2.0-Serial", hwid="USB VID:PID=1A86:7523 LOCATION=1-2",
                    vid=0x1A86, pid=0x7523, serial_number=None, manufacturer="QinHeng"),
    SimpleNamespace(device="/dev/ttyACM1", description="FT232R", hwid="USB VID:PID=0403:6001", vid=0x0403,
                    pid=0x6001, serial_number="A1", manufacturer="FTDI"),
    SimpleNamespace(device="/dev/ttyACM0", description="Arduino Uno", hwid="USB VID:PID=2341:0043 SER=7563",
                    vid=0x2341, pid=0x0043, serial_number="7563", manufacturer="Arduino (www.arduino.cc)"),
    SimpleNamespace(device="/dev/ttyACM2", description="Arduino Uno", hwid="USB VID:PID=2A03:0043", vid=0x2A03,
                    pid=0x0043, serial_number=None, manufacturer="Arduino Srl"),
]


def _run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main(argv)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture
def fake_ports(monkeypatch):
    from serial.tools import list_ports

    monkeypatch.setattr(list_ports, "comports", lambda *a, **k: list(FAKE_PORTS))


def test_list_marks_the_uno_ids(fake_ports):
    code, out, err = _run(["device", "list", "--json"])
    assert code == 0, err
    obj = json.loads(out)
    by = {p["device"]: p for p in obj["ports"]}
    assert [p["device"] for p in obj["ports"]] == sorted(by)
    assert by["/dev/ttyACM0"]["board"] == "Arduino Uno" and by["/dev/ttyACM0"]["usb_id"] == "2341:0043"
    assert by["/dev/ttyACM2"]["board"] == "Arduino Uno"
    assert by["/dev/ttyUSB0"]["board"] == "likely Uno clone (CH340)" and by["/dev/ttyUSB0"]["uno"]
    assert by["/dev/ttyACM1"]["board"] is None and not by["/dev/ttyACM1"]["uno"]  # an FTDI adapter is not marked
    assert by["/dev/ttyS0"]["usb_id"] is None and by["/dev/ttyS0"]["board"] is None
    assert obj["uno_ports"] == ["/dev/ttyACM0", "/dev/ttyACM2", "/dev/ttyUSB0"]


def test_list_text_and_no_ports(fake_ports, monkeypatch):
    code, out, _ = _run(["device", "list"])
    assert code == 0
    line = next(s for s in out.splitlines() if s.startswith("/dev/ttyUSB0"))
    assert "1A86:7523" in line and "likely Uno clone" in line
    assert "Arduino Uno" not in next(s for s in out.splitlines() if s.startswith("/dev/ttyACM1"))
    from serial.tools import list_ports

    monkeypatch.setattr(list_ports, "comports", lambda *a, **k: [])
    code, out, _ = _run(["device", "list"])
    assert code == 0 and "no serial ports found" in out


FAKE_AVRDUDE = """\
#!{python}
import json, sys
args = sys.argv[1:]
expected = ["-p", "atmega328p", "-c", "arduino", "-b", "115200", "-P", {port!r}, "-U", "flash:w:{hex}:i"]
with open({log!r}, "a") as f:
    f.write(json.dumps(args) + "\\n")
if {fail!r}:
    print("avrdude: stk500_recv(): programmer is not responding", file=sys.stderr)
    sys.exit(1)
if args != expected:
    print("fake avrdude: unexpected arguments " + repr(args), file=sys.stderr)
    sys.exit(3)
print("avrdude: 4242 bytes of flash verified", file=sys.stderr)
"""


def _fake_avrdude(tmp_path: Path, port: str, hex_file: Path, fail: bool = False) -> Path:
    """A fake avrdude in its own bin folder; returns the file it logs its arguments to."""
    bindir = tmp_path / "bin"
    bindir.mkdir(exist_ok=True)
    log = tmp_path / "avrdude-args.jsonl"
    script = bindir / "avrdude"
    script.write_text(FAKE_AVRDUDE.format(python=sys.executable, port=port, hex=hex_file, log=str(log), fail=fail))
    script.chmod(0o755)
    return log


@pytest.fixture
def build_dir(tmp_path, monkeypatch):
    """A firmware build folder with both hex files (small images with the build's marker)."""
    d = tmp_path / "firmware" / "build"
    d.mkdir(parents=True)
    (d / flash.ROBOT_HEX).write_text(firmware_hex("robot"))
    (d / flash.RIG_HEX).write_text(firmware_hex("rig"))
    monkeypatch.setattr(flash, "firmware_build_dirs", lambda: [d])
    return d


def _twin_behind(monkeypatch, port: str, url: str) -> None:
    """Make the driver open ``url`` when asked for ``port`` (the flashed board is the twin)."""
    real_init = driver.Device.__init__

    def init(self, u, **kw):
        real_init(self, url if u == port else u, **kw)

    monkeypatch.setattr(driver.Device, "__init__", init)


@pytest.mark.parametrize("rig", [False, True])
def test_flash_runs_avrdude_with_the_uno_settings_then_hello(tmp_path, build_dir, monkeypatch, rig):
    port = "/dev/ttyACM0"
    hex_file = build_dir / (flash.RIG_HEX if rig else flash.ROBOT_HEX)
    log = _fake_avrdude(tmp_path, port, hex_file)
    monkeypatch.setenv("PATH", str(tmp_path / "bin"))
    _twin_behind(monkeypatch, port, "sim://?rig=1" if rig else "sim://")
    code, out, err = _run(["device", "flash", "--port", port, "--json"] + (["--rig"] if rig else []))
    assert code == 0, err
    obj = json.loads(out)
    assert len(log.read_text().splitlines()) == 1  # avrdude ran once
    assert obj["hex"] == str(hex_file) and obj["confirmed"] and obj["problems"] == []
    assert obj["rig"] is rig and obj["firmware"] == [L.FW_MAJOR, L.FW_MINOR, L.FW_PATCH]


def test_flash_the_wrong_build_is_a_device_error(tmp_path, build_dir, monkeypatch):
    """The robot hex flashed, but the board answers as the rig build: exit 4, said why."""
    port = "/dev/ttyACM0"
    _fake_avrdude(tmp_path, port, build_dir / flash.ROBOT_HEX)
    monkeypatch.setenv("PATH", str(tmp_path / "bin"))
    _twin_behind(monkeypatch, port, "sim://?rig=1")
    code, out, err = _run(["device", "flash", "--port", port])
    assert code == 4 and "reports the rig build, expected the robot build" in err


def test_flash_avrdude_failure_is_a_device_error(tmp_path, build_dir, monkeypatch):
    port = "/dev/ttyACM0"
    _fake_avrdude(tmp_path, port, build_dir / flash.ROBOT_HEX, fail=True)
    monkeypatch.setenv("PATH", str(tmp_path / "bin"))
    code, out, err = _run(["device", "flash", "--port", port])
    assert code == 4 and "avrdude failed (exit 1)" in err and "programmer is not responding" in err


def test_flash_without_avrdude_names_it(tmp_path, build_dir, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path / "empty-bin"))
    code, out, err = _run(["device", "flash", "--port", "/dev/ttyACM0"])
    assert code == 2 and "avrdude is not installed" in err and "apt-get install avrdude" in err
    assert "Traceback" not in err and out == ""


def test_flash_without_the_hex_names_make(tmp_path, monkeypatch):
    port = "/dev/ttyACM0"
    empty = tmp_path / "firmware" / "build"
    monkeypatch.setattr(flash, "firmware_build_dirs", lambda: [empty])
    log = _fake_avrdude(tmp_path, port, empty / flash.ROBOT_HEX)
    monkeypatch.setenv("PATH", str(tmp_path / "bin"))
    for extra, needle in (([], "`make -C firmware`"), (["--rig"], "`make -C firmware rig`")):
        code, out, err = _run(["device", "flash", "--port", port] + extra)
        assert code == 2 and needle in err and "not built" in err, err
    assert not log.exists()  # avrdude never ran


def test_flash_both_missing_are_named_together(tmp_path, monkeypatch):
    monkeypatch.setattr(flash, "firmware_build_dirs", lambda: [tmp_path / "nothing"])
    monkeypatch.setenv("PATH", str(tmp_path / "empty-bin"))
    code, _, err = _run(["device", "flash", "--port", "/dev/ttyACM0"])
    assert code == 2 and "apt-get install avrdude" in err and "make -C firmware" in err


def test_flash_refuses_a_url_port(build_dir):
    code, _, err = _run(["device", "flash", "--port", "sim://"])
    assert code == 2 and "'sim://'" in err and "serial port" in err


def test_flash_custom_hex(tmp_path, monkeypatch):
    port = "/dev/ttyACM0"
    hex_file = tmp_path / "mine.hex"
    hex_file.write_text(firmware_hex("robot"))
    log = _fake_avrdude(tmp_path, port, hex_file)
    monkeypatch.setenv("PATH", str(tmp_path / "bin"))
    _twin_behind(monkeypatch, port, "sim://")
    code, out, err = _run(["device", "flash", "--port", port, "--hex", str(hex_file)])
    assert code == 0, err
    assert f"flash:w:{hex_file}:i" in log.read_text() and "HELLO: protocol" in out


@pytest.mark.hil
def test_flash_confirms_on_the_firmware_in_simavr(tmp_path, monkeypatch, firmware_build):
    """The real robot hex (make -C firmware) 'flashed' by the fake avrdude to simavr's pty, then
    HELLO from the firmware itself: no redirection of the port."""
    from device_boards import FIRMWARE_DIR, ROBOT_ELF, SimavrBoard

    board = SimavrBoard(ROBOT_ELF, tmp_path / "pins.txt")
    try:
        hex_file = FIRMWARE_DIR / "build" / flash.ROBOT_HEX
        monkeypatch.setattr(flash, "firmware_build_dirs", lambda: [FIRMWARE_DIR / "build"])
        _fake_avrdude(tmp_path, board.url, hex_file)
        monkeypatch.setenv("PATH", str(tmp_path / "bin"))
        code, out, err = _run(["device", "flash", "--port", board.url, "--json"])
    finally:
        board.close()
    assert code == 0, err
    obj = json.loads(out)
    assert obj["confirmed"] and obj["rig"] is False and obj["firmware"] == [L.FW_MAJOR, L.FW_MINOR, L.FW_PATCH]


def test_fake_avrdude_refuses_other_arguments(tmp_path):
    """The fake avrdude can fail: a different baud rate is refused (exit 3)."""
    import subprocess

    hex_file = tmp_path / "x.hex"
    _fake_avrdude(tmp_path, "/dev/ttyACM0", hex_file)
    cmd = flash.avrdude_command(str(tmp_path / "bin" / "avrdude"), "/dev/ttyACM0", hex_file)
    assert subprocess.run(cmd, capture_output=True).returncode == 0
    cmd[cmd.index("115200")] = "57600"
    assert subprocess.run(cmd, capture_output=True).returncode == 3


def _bad_checksum_on_line_7() -> str:
    lines = firmware_hex().splitlines()
    lines[6] = lines[6][:-2] + ("00" if lines[6][-2:] != "00" else "01")
    return "\n".join(lines) + "\n"


def _too_large() -> str:
    """A marked image one 16-byte record past the application flash (valid records, written here)."""
    body = bytearray(flash.APP_FLASH_BYTES + 16)
    m = marker("robot")
    body[0x86:0x86 + len(m)] = m
    return intel_hex([(0, bytes(body))])


NOT_OURS = {
    "empty": (b"", "is not Intel HEX: the file is empty"),
    "binary junk": (bytes((i * 151 + 7) % 256 for i in range(512)), "is not Intel HEX: line 1 does not start with ':'"),
    "png": (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\x00\x00\x01\x00", "is not Intel HEX: line 1 does not start"),
    "text": (b"featherstar firmware, robot build\n", "is not Intel HEX: line 1 does not start with ':'"),
    "bad checksum": (_bad_checksum_on_line_7().encode(), "is not Intel HEX: checksum wrong on line 7"),
    "no end record": (firmware_hex().replace(":00000001FF\n", "").encode(), "is not Intel HEX: no end record"),
    "too large": (_too_large().encode(), f"ends at 0x7E10, past the {flash.APP_FLASH_BYTES}-byte application flash"),
    "only an end record": (b":00000001FF\n", "is Intel HEX with no data"),
    "no marker": (intel_hex([(0, bytes(range(256)) * 8)]).encode(), "has no featherstar build marker: not our"),
    "other protocol major": (firmware_hex(mark=marker("robot", proto=(L.PROTO_MAJOR + 1, 0))).encode(),
                             f"speaks protocol {L.PROTO_MAJOR + 1}.0 (marker 'FEATHERSTAR-FW kind=robot proto="
                             f"{L.PROTO_MAJOR + 1}.0"),
    "unreadable marker": (firmware_hex(mark=b"FEATHERSTAR-FW kind=boat\0").encode(), "marker that cannot be read"),
    "rig without --rig": (firmware_hex("rig").encode(), "is the rig firmware (marker 'FEATHERSTAR-FW kind=rig "
                                                        "proto="),
}


@pytest.mark.parametrize("case", sorted(NOT_OURS))
def test_flash_refuses_what_is_not_our_firmware(tmp_path, monkeypatch, case):
    """Refused before avrdude runs, exit 2, the file and what was found named."""
    content, needle = NOT_OURS[case]
    port = "/dev/ttyACM0"
    hex_file = tmp_path / "given.hex"
    hex_file.write_bytes(content)
    log = _fake_avrdude(tmp_path, port, hex_file)
    monkeypatch.setenv("PATH", str(tmp_path / "bin"))
    code, out, err = _run(["device", "flash", "--port", port, "--hex", str(hex_file)])
    assert code == 2 and f"{hex_file} " in err and needle in err, err
    assert "Traceback" not in err and out == "" and not log.exists()  # avrdude never ran


def test_flash_refuses_the_robot_build_with_rig(tmp_path, build_dir, monkeypatch):
    """--rig with the robot hex (given, or in the rig hex's place) is refused; so is the rig hex
    under the robot's name."""
    port = "/dev/ttyACM0"
    robot = build_dir / flash.ROBOT_HEX
    log = _fake_avrdude(tmp_path, port, robot)
    monkeypatch.setenv("PATH", str(tmp_path / "bin"))
    code, _, err = _run(["device", "flash", "--port", port, "--rig", "--hex", str(robot)])
    assert code == 2 and "is the robot firmware" in err and "but --rig was given" in err
    robot.write_text(firmware_hex("rig"))
    code, _, err = _run(["device", "flash", "--port", port])
    assert code == 2 and f"{robot} is the rig firmware" in err and "but --rig was not given" in err
    assert not log.exists()


@pytest.fixture(scope="module")
def real_hex():
    """The robot and rig hex files of ``make -C firmware firmware rig`` (the AVR tools are needed)."""
    import shutil
    import subprocess

    from device_boards import FIRMWARE_DIR

    missing = [t for t in ("make", "avr-g++", "avr-objcopy") if shutil.which(t) is None]
    if missing:
        pytest.fail(f"tools to build the firmware are missing: {', '.join(missing)} (Debian: gcc-avr avr-libc "
                    "binutils-avr arduino-core-avr)", pytrace=False)
    r = subprocess.run(["make", "-s", "-C", str(FIRMWARE_DIR), "firmware", "rig"], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.fail(f"make -C firmware firmware rig failed:\n{r.stdout}\n{r.stderr}", pytrace=False)
    return FIRMWARE_DIR / "build" / flash.ROBOT_HEX, FIRMWARE_DIR / "build" / flash.RIG_HEX


def test_the_real_builds_carry_their_marker(real_hex, tmp_path, monkeypatch):
    """Our robot hex is accepted as the robot build, the rig hex only with --rig: the marker of
    firmware/featherstar/build_marker.cpp survives the link (--gc-sections) and objcopy."""
    robot, rig = real_hex
    expected = dict(protocol=(L.PROTO_MAJOR, L.PROTO_MINOR), firmware=(L.FW_MAJOR, L.FW_MINOR, L.FW_PATCH))
    m = flash.check_firmware(robot, rig=False)
    assert (m.kind, m.protocol, m.firmware) == ("robot", expected["protocol"], expected["firmware"])
    assert m.text == marker("robot").rstrip(b"\0").decode()
    m = flash.check_firmware(rig, rig=True)
    assert (m.kind, m.protocol, m.firmware) == ("rig", expected["protocol"], expected["firmware"])
    with pytest.raises(flash.FlashSetupError, match="is the rig firmware .* but --rig was not given"):
        flash.check_firmware(rig, rig=False)
    with pytest.raises(flash.FlashSetupError, match="is the robot firmware .* but --rig was given"):
        flash.check_firmware(robot, rig=True)
    # and through plan_flash, as `device flash` calls it, with the build folder of the checkout
    _fake_avrdude(tmp_path, "/dev/ttyACM0", robot)
    monkeypatch.setenv("PATH", str(tmp_path / "bin"))
    monkeypatch.setattr(flash, "firmware_build_dirs", lambda: [robot.parent])
    assert flash.plan_flash("/dev/ttyACM0").marker.kind == "robot"
    assert flash.plan_flash("/dev/ttyACM0", rig=True).marker.kind == "rig"
    with pytest.raises(flash.FlashSetupError, match="but --rig was not given"):
        flash.plan_flash("/dev/ttyACM0", hex_file=rig)
