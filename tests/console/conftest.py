"""Fixtures of the console tests: sessions on the sim:// twin with a recorder, counting what is
sent to the board."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))  # for console_helpers (which adds tests/device)
import console_helpers  # noqa: E402,F401
from device_boards import ROBOT_ELF, SimavrBoard, build_all  # noqa: E402

import featherstar.device  # noqa: F401  (registers sim://)
from featherstar.console.recorder import Recorder
from featherstar.console.session import ConsoleSession
from featherstar.device import protocol as P
from featherstar.device.config import SafetyConfig
from featherstar.device.driver import Device

#: Commands that only read or feed the link (the loop sends them all the time).
POLLS = {P.Cmd.STATUS, P.Cmd.HEARTBEAT}


class CountingDevice(Device):
    """A Device that remembers the command byte of every request it writes."""

    def __init__(self, *a, **k):
        super().__init__(*a, **k)
        self.sent: list[int] = []

    def _write(self, data: bytes) -> None:
        self.sent.append(data[1])
        super()._write(data)

    def actions(self) -> list[str]:
        """Names of the commands sent other than polls."""
        return [P.Cmd(c).name for c in self.sent if c not in POLLS]


@pytest.fixture
def make_session(tmp_path):
    """``make_session(url="sim://", **kw)`` -> an open ConsoleSession recording to tmp_path."""
    made = []

    def make(url: str = "sim://", **kw) -> ConsoleSession:
        kw.setdefault("safety", SafetyConfig(watchdog_ms=300))
        rec = Recorder(tmp_path / f"session-{len(made)}.jsonl", {"port": url})
        s = ConsoleSession(url, recorder=rec, device_factory=CountingDevice, **kw)
        made.append(s)
        return s.open()

    yield make
    for s in made:
        s.close()


@pytest.fixture
def simavr_board(tmp_path):
    """The robot firmware in simavr (real time), its pin log in tmp_path/pins.txt."""
    build_all()
    b = SimavrBoard(ROBOT_ELF, tmp_path / "pins.txt")
    yield b
    b.close()
