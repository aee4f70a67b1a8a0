"""Flashing the board: avrdude with the Uno bootloader's settings, then HELLO to confirm.

The Uno's bootloader (optiboot) speaks the STK500v1 protocol (avrdude's ``-c arduino``) at
115200 baud on an ATmega328P; the hex files come from ``make -C firmware`` (robot:
``firmware/build/featherstar.hex``) and ``make -C firmware rig`` (``featherstar-rig.hex``).
Everything that can be missing (avrdude, the hex, a real port) is checked by :func:`plan_flash`
before avrdude runs; :class:`FlashSetupError` (a ValueError: bad input, exit 2) names what is
missing and how to get it.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import shutil
import subprocess
from pathlib import Path

from featherstar.device.errors import DeviceError

log = logging.getLogger(__name__)

MCU = "atmega328p"
PROGRAMMER = "arduino"
#: optiboot's baud rate on the Uno (Arduino's boards.txt: uno.upload.speed=115200)
BAUD = 115200
ROBOT_HEX = "featherstar.hex"
RIG_HEX = "featherstar-rig.hex"
#: seconds avrdude may take: a 32 KiB write and verify at 115200 baud takes about 10 s
AVRDUDE_TIMEOUT_S = 120.0


class FlashSetupError(ValueError):
    """Something the flash needs is missing (avrdude, the hex file) or the port is not a serial
    port: bad input, reported before anything runs."""


def firmware_build_dirs() -> list[Path]:
    """Where ``make -C firmware`` puts its hex files: the source tree's ``firmware/build`` (an
    editable install) and ``./firmware/build``."""
    repo = Path(__file__).resolve().parents[3]
    dirs = [repo / "firmware" / "build", Path.cwd() / "firmware" / "build"]
    out: list[Path] = []
    for d in dirs:
        if d not in out:
            out.append(d)
    return out


def default_hex(rig: bool) -> Path | None:
    """The first existing hex of the robot (or rig) build in :func:`firmware_build_dirs`."""
    for d in firmware_build_dirs():
        p = d / (RIG_HEX if rig else ROBOT_HEX)
        if p.is_file():
            return p
    return None


def avrdude_command(avrdude: str, port: str, hex_file: str | Path) -> list[str]:
    """avrdude's command line writing ``hex_file`` (Intel hex) through the Uno's bootloader at ``port``."""
    return [avrdude, "-p", MCU, "-c", PROGRAMMER, "-b", str(BAUD), "-P", port, "-U", f"flash:w:{hex_file}:i"]


@dataclasses.dataclass(frozen=True)
class FlashPlan:
    """What :func:`flash` will run: the avrdude executable, the port, the hex and whether it is
    the rig build (None for a ``--hex`` of unknown build)."""

    avrdude: str
    port: str
    hex_file: Path
    rig: bool | None

    @property
    def command(self) -> list[str]:
        return avrdude_command(self.avrdude, self.port, self.hex_file)


def plan_flash(port: str, rig: bool = False, hex_file: str | Path | None = None) -> FlashPlan:
    """Check everything the flash needs; FlashSetupError naming each missing piece otherwise."""
    if "://" in port:
        raise FlashSetupError(f"--port must be the board's serial port (e.g. /dev/ttyACM0, see `featherstar device "
                              f"list`), got the URL {port!r}: avrdude cannot flash a pyserial URL or the sim:// twin")
    problems = []
    avrdude = shutil.which("avrdude")
    if avrdude is None:
        problems.append("avrdude is not installed (not found on PATH); install it: `apt-get install avrdude`")
    if hex_file is not None:
        hex_path: Path | None = Path(hex_file)
        if not Path(hex_file).is_file():
            problems.append(f"hex file {str(hex_file)!r} does not exist")
        build: bool | None = True if rig else None
    else:
        hex_path = default_hex(rig)
        build = rig
        if hex_path is None:
            where = " or ".join(str(d / (RIG_HEX if rig else ROBOT_HEX)) for d in firmware_build_dirs())
            problems.append(f"the {'rig' if rig else 'robot'} firmware is not built ({where} not found); build it: "
                            f"`make -C firmware{' rig' if rig else ''}` (or give --hex FILE)")
    if problems or avrdude is None or hex_path is None:
        raise FlashSetupError("cannot flash: " + "; ".join(problems))
    return FlashPlan(avrdude, port, hex_path, build)


def run_avrdude(plan: FlashPlan, timeout: float = AVRDUDE_TIMEOUT_S) -> str:
    """Run avrdude; returns its output (it reports on stderr). DeviceError with the end of that
    output when it fails or takes longer than ``timeout`` [s]."""
    log.info("flashing %s with %s", plan.port, plan.hex_file)
    try:
        done = subprocess.run(plan.command, capture_output=True, text=True, timeout=timeout,
                              env=dict(os.environ, LC_ALL="C"))
    except subprocess.TimeoutExpired as exc:
        raise DeviceError(f"avrdude did not finish flashing {plan.port} within {timeout:g} s") from exc
    except OSError as exc:
        raise DeviceError(f"cannot run avrdude ({plan.avrdude}): {exc}") from exc
    text = (done.stdout or "") + (done.stderr or "")
    if done.returncode != 0:
        tail = "\n".join(text.strip().splitlines()[-6:])
        raise DeviceError(f"avrdude failed (exit {done.returncode}) flashing {plan.hex_file} to {plan.port}: {tail}")
    return text
