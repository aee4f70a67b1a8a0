"""The protocol's shared numbers: the committed generated files are what the table gives.

firmware/gen_limits.py writes fs_limits.h, featherstar/device/limits.py and PROTOCOL.md's limits
section from firmware/protocol_limits.toml; here it regenerates them in a temporary folder and
the committed copies must be byte for byte the same (else: run `make -C firmware limits`).
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from device_boards import FIRMWARE_DIR, ROOT

from featherstar.device import limits as L

GENERATED = ("firmware/featherstar/fs_limits.h", "src/featherstar/device/limits.py", "firmware/PROTOCOL.md")


@pytest.mark.parametrize("rel", GENERATED)
def test_generated_limits_are_current(tmp_path, rel):
    subprocess.run([sys.executable, str(FIRMWARE_DIR / "gen_limits.py"), "--out", str(tmp_path)], check=True)
    assert (tmp_path / rel).read_text(encoding="utf-8") == (ROOT / rel).read_text(encoding="utf-8"), \
        f"{rel} is stale: run `make -C firmware limits`"


def test_python_limits_match_the_table():
    """The imported module holds every entry of the table with its value."""
    import tomllib

    from featherstar.device import limits

    table = tomllib.loads((FIRMWARE_DIR / "protocol_limits.toml").read_text(encoding="utf-8"))
    values = {name: e["value"] for section in table.values() for name, e in section.items()}
    assert {name: getattr(limits, name) for name in values} == values


def test_protocol_enums_name_every_code_of_the_table():
    """Each message, status and event code in the table is one member of the host's enums, and back."""
    from featherstar.device import limits
    from featherstar.device.protocol import Cmd, Event, Msg, Status

    def table(prefix):
        return {n.removeprefix(prefix): getattr(limits, n) for n in dir(limits) if n.startswith(prefix)}

    assert {m.name: int(m) for m in Cmd} == table("CMD_")
    assert {m.name: int(m) for m in Msg} == table("MSG_")
    assert {m.name: int(m) for m in Event} == table("EVENT_")
    assert {m.name: int(m) for m in Status} == {"OK": limits.OK} | table("ERR_")


@pytest.mark.parametrize("command", [["device", "run", "--port", "sim://"],
                                     ["rig", "measure", "--port", "sim://?rig=1", "--out", "never"]])
def test_an_amplitude_over_the_mechanisms_40_deg_is_refused_before_the_board(command, capsys, tmp_path,
                                                                             monkeypatch):
    from featherstar.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(command + ["--rise", "0.1", "--fall", "0.5", "--hold", "0", "--amplitude-deg", "41"]) == 2
    err = capsys.readouterr().err
    assert "--amplitude-deg" in err and "(0, 40] deg" in err
    assert not (tmp_path / "never").exists()


def test_the_board_and_the_twin_refuse_a_stroke_over_40_deg():
    from featherstar.device import Device
    from featherstar.device.errors import DeviceRejected
    from featherstar.stroke import Stroke

    assert L.AMPLITUDE_MAX_CDEG == 4000
    with Device("sim://?eeprom=off") as d:
        d.set_stroke(1, Stroke.from_deg(0.1, 0.5, 0.0, 40.0))
        with pytest.raises(DeviceRejected):
            d.set_stroke(1, Stroke.from_deg(0.1, 0.5, 0.0, 40.5))
