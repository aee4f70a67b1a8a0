"""Flashing the board: avrdude with the Uno bootloader's settings, then HELLO to confirm.

The Uno's bootloader (optiboot) speaks the STK500v1 protocol (avrdude's ``-c arduino``) at
115200 baud on an ATmega328P; the hex files come from ``make -C firmware`` (robot:
``firmware/build/featherstar.hex``) and ``make -C firmware rig`` (``featherstar-rig.hex``).
Everything that can be missing (avrdude, the hex, a real port) is checked by :func:`plan_flash`
before avrdude runs, and so is the hex itself (:func:`check_firmware`): valid Intel HEX
(:mod:`featherstar.device.hexfile`), within the application flash, and our firmware of the build
asked for, by the marker ``firmware/featherstar/build_marker.cpp`` puts in flash
(``FEATHERSTAR-FW kind=robot proto=1.0 fw=1.0.2``). :class:`FlashSetupError` (a ValueError: bad
input, exit 2) names what is missing or wrong and how to get it right.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import re
import shutil
import subprocess
from pathlib import Path

from featherstar.device import hexfile
from featherstar.device import limits as L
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
#: the Uno's application flash [bytes]: the ATmega328P's 32 KiB less the 512 bytes of the optiboot
#: bootloader at its top (Arduino's boards.txt: uno.upload.maximum_size=32256)
APP_FLASH_BYTES = 32256
#: how the build marker starts (firmware/featherstar/build_marker.cpp writes it)
MARKER_PREFIX = b"FEATHERSTAR-FW "
_MARKER = re.compile(rb"FEATHERSTAR-FW kind=(robot|rig) proto=(\d+)\.(\d+) fw=(\d+)\.(\d+)\.(\d+)")
#: the longest marker read [bytes], its NUL included
_MARKER_MAX = 96


class FlashSetupError(ValueError):
    """Something the flash needs is missing (avrdude, the hex file), the hex is not our firmware
    of the build asked for, or the port is not a serial port: bad input, reported before anything
    runs."""


@dataclasses.dataclass(frozen=True)
class BuildMarker:
    """The build marker of a firmware image: ``kind`` "robot" or "rig", the ``protocol`` (major,
    minor) and ``firmware`` (major, minor, patch) it was built with, and its ``text``."""

    kind: str
    protocol: tuple[int, int]
    firmware: tuple[int, int, int]
    text: str

    @property
    def rig(self) -> bool:
        return self.kind == "rig"


def read_marker(image: hexfile.HexImage, name: str = "the image") -> BuildMarker | None:
    """The build marker in ``image``, None without one; FlashSetupError (naming ``name``) when it
    cannot be read or there are several."""
    hits = image.find(MARKER_PREFIX)
    if not hits:
        return None
    if len(hits) > 1:
        where = ", ".join(f"0x{a:04X}" for a in hits)
        raise FlashSetupError(f"{name} holds {len(hits)} featherstar build markers (at {where}): not one build")
    raw = image.run_from(hits[0], _MARKER_MAX)
    text, nul, _ = raw.partition(b"\0")
    m = _MARKER.fullmatch(text)
    if not nul or m is None:
        raise FlashSetupError(f"{name} holds a featherstar build marker that cannot be read: {text[:_MARKER_MAX]!r}")
    n = [int(g) for g in m.groups()[1:]]
    return BuildMarker(m.group(1).decode(), (n[0], n[1]), (n[2], n[3], n[4]), text.decode("ascii"))


def check_firmware(hex_file: str | Path, rig: bool) -> BuildMarker:
    """Check that ``hex_file`` is Intel HEX that fits the application flash and is our firmware of
    the build asked for (rig or robot) and of this host's protocol major; its marker, or
    FlashSetupError naming the file and what was found."""
    name = str(hex_file)
    try:
        image = hexfile.read(hex_file)
    except hexfile.HexError as exc:
        raise FlashSetupError(str(exc)) from None
    except OSError as exc:
        raise FlashSetupError(f"cannot read {name}: {exc.strerror or exc}") from None
    if image.end > APP_FLASH_BYTES:
        raise FlashSetupError(f"{name} ends at 0x{image.end:04X}, past the {APP_FLASH_BYTES}-byte application flash "
                              f"(0x0000-0x{APP_FLASH_BYTES - 1:04X}; the Uno's bootloader is above it)")
    if not image.size:
        raise FlashSetupError(f"{name} is Intel HEX with no data: not our firmware")
    marker = read_marker(image, name)
    build = f"`make -C firmware{' rig' if rig else ''}`"
    if marker is None:
        raise FlashSetupError(f"{name} has no featherstar build marker: not our firmware (no "
                              f"{MARKER_PREFIX.decode().strip()!r} in its image; build it: {build})")
    if marker.protocol[0] != L.PROTO_MAJOR:
        raise FlashSetupError(f"{name} speaks protocol {marker.protocol[0]}.{marker.protocol[1]} (marker "
                              f"{marker.text!r}), this host speaks {L.PROTO_MAJOR}.x (build it: {build})")
    if marker.rig != rig:
        raise FlashSetupError(f"{name} is the {marker.kind} firmware (marker {marker.text!r}), but --rig was "
                              f"{'given' if rig else 'not given'}")
    return marker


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
    the rig build (None for a ``--hex`` without ``--rig``), and the hex's build marker."""

    avrdude: str
    port: str
    hex_file: Path
    rig: bool | None
    marker: BuildMarker | None = None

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
    marker = None
    if hex_path is not None and hex_path.is_file():
        try:
            marker = check_firmware(hex_path, rig)
        except FlashSetupError as exc:
            problems.append(str(exc))
    if problems or avrdude is None or hex_path is None:
        raise FlashSetupError("cannot flash: " + "; ".join(problems))
    return FlashPlan(avrdude, port, hex_path, build, marker)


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
