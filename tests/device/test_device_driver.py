"""Host driver and CLI details that need no board: errors, timeouts, reconnects, validation."""

from __future__ import annotations

import json
import time

import pytest
import serial

from featherstar.cli import main
from featherstar.output import EXIT_DEVICE_ERROR
from featherstar.device import limits as L
from featherstar.device import (BadState, Device, DeviceError, DeviceTimeout, OutOfRange, SafetyConfig, ServoConfig,
                                parse_target)
from featherstar.stroke import Stroke


def test_timeout_is_a_timeout_error():
    # loop:// echoes our own requests back: no reply ever comes.
    d = Device("loop://", timeout=0.1, open_timeout=0.3, retries=1)
    with pytest.raises(TimeoutError, match="no HELLO reply from loop:// within 0.3 s"):
        d.open()
    assert issubclass(DeviceTimeout, OSError) and issubclass(DeviceTimeout, DeviceError)
    assert issubclass(OutOfRange, ValueError) and issubclass(OutOfRange, DeviceError)
    with pytest.raises(DeviceError, match="not open"):   # a failed open leaves no port behind
        d.port


def test_unopenable_port_is_a_device_error():
    with pytest.raises(DeviceError, match="cannot open device /nonexistent/tty"):
        Device("/nonexistent/tty").open()


def test_reconnects_after_the_link_breaks():
    with Device("sim://", timeout=0.5) as d:
        d.heartbeat()
        old = d._port
        d._port.close()             # the USB cable is pulled and put back
        assert d.heartbeat() >= 0   # the driver reopened the port and handshook again
        assert d._port is not old and d._port.is_open and d.info.protocol == (L.PROTO_MAJOR, L.PROTO_MINOR)
        assert d._port.board.session  # a new board session: the HELLO went to the new port


def test_twin_url_options_are_checked():
    with pytest.raises(DeviceError, match="unknown sim:// option 'bogus'"):
        Device("sim://?bogus=1").open()
    assert "featherstar.device.urlhandler" in serial.protocol_handler_packages


@pytest.mark.parametrize("text, expected", [("1:1", (1, 1)), ("2:6", (2, 6))])
def test_parse_target(text, expected):
    assert parse_target(text) == expected


@pytest.mark.parametrize("text", ["0:1", "3:1", "1:7", "1", "a:b", "1:2:3"])
def test_parse_target_rejects(text):
    with pytest.raises(ValueError, match="LAYER:SLOT"):
        parse_target(text)


def test_settings_are_validated_when_built():
    with pytest.raises(ValueError, match="detach max pulse must be a finite number in \\[1, 500\\] ms, got 600"):
        SafetyConfig(max_pulse_ms=600)
    with pytest.raises(ValueError, match="min pulse must be < max pulse"):
        ServoConfig(min_us=2000, max_us=1000)
    with pytest.raises(ValueError, match="layer must be an integer in 1..2"):
        Device("sim://").set_stroke(3, Stroke.from_deg(0.1, 0.5, 0.0))


def test_cli_device_commands_on_the_twin(capsys):
    assert main(["device", "info", "--port", "sim://", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["protocol"] == [L.PROTO_MAJOR, L.PROTO_MINOR] and info["status"]["running"] is False
    assert main(["device", "run", "--port", "sim://", "--layer", "1", "--rise", "0.1", "--fall", "0.2",
                 "--hold", "0", "--duration", "0.7", "--json"]) == 0
    run = json.loads(capsys.readouterr().out)
    assert run["cycles"][0] >= 1 and not run["watchdog_tripped"]
    assert main(["device", "detach", "--port", "sim://", "2:5", "--pulse-ms", "100", "--json"]) == 0
    det = json.loads(capsys.readouterr().out)
    assert det["pulse_ms"] == 100 and det["detached"] == ["2:5"]


def test_cli_device_error_exit_code(capsys):
    assert main(["device", "info", "--port", "/nonexistent/tty"]) == EXIT_DEVICE_ERROR
    assert "device error" in capsys.readouterr().err


def test_twin_keeps_detached_slots_across_opens_with_eeprom(tmp_path):
    url = f"sim://?eeprom={tmp_path / 'eeprom.json'}"
    with Device(url) as d:
        d.detach(2, 2, pulse_ms=10)
    with Device(url) as d:                    # a new session: the board remembers
        assert d.status().detached == ((2, 2),)
        with pytest.raises(BadState):
            d.arm(2, 2)
        assert d.refit([(2, 2)]) == ()
    with Device(url) as d:
        assert d.status().detached == ()


def test_handshakes_again_when_the_board_restarted():
    with Device("sim://", timeout=0.5) as d:
        d.port.board.session = False          # what a reset does to the board's state
        assert d.status().running is False     # NO_SESSION -> handshake -> retried


def test_twin_speed_runs_the_board_clock_faster():
    with Device("sim://?speed=4") as d:
        t0 = d.heartbeat()
        time.sleep(0.25)
        assert d.heartbeat() - t0 >= 4 * 250 * 0.9    # board ms per 250 wall ms, 10 % for scheduling
    with pytest.raises(DeviceError, match=r"speed must be a finite number in \(0, 100\]"):
        Device("sim://?speed=0").open()


def test_cli_run_names_a_tripped_watchdog(monkeypatch, capsys):
    # the host falls silent for 1.3 s (longer than the 1 s watchdog) while the stroke runs
    monkeypatch.setattr(Device, "keepalive", lambda self, duration, *a, **k: time.sleep(1.3))
    rc = main(["device", "run", "--port", "sim://", "--rise", "0.1", "--fall", "0.2", "--hold", "0",
               "--duration", "1", "--json"])
    out = capsys.readouterr()
    assert rc == EXIT_DEVICE_ERROR and json.loads(out.out)["watchdog_tripped"] is True
    assert "watchdog stopped the stroke (board event WATCHDOG" in out.err
