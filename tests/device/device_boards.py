"""Test boards: the firmware in simavr (through hil/featherstar-hil) or the sim:// twin, and a
parser of the pin log both write (``E cycle pin level`` / ``H cycle n value`` / ``U cycle byte`` received /
``T cycle byte`` sent, 16 MHz cycles)."""

from __future__ import annotations

import dataclasses
import os
import select
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest

from featherstar.device import codec

ROOT = Path(__file__).resolve().parents[2]
FIRMWARE_DIR = ROOT / "firmware"
HIL_DIR = ROOT / "hil"
F_CPU = 16_000_000
ROBOT_ELF = FIRMWARE_DIR / "build" / "featherstar.elf"
RIG_ELF = FIRMWARE_DIR / "build" / "featherstar-rig.elf"
HARNESS = HIL_DIR / "build" / "featherstar-hil"
CODEC_LIB = FIRMWARE_DIR / "build" / "host" / "libfscodec.so"
CODEC_FUZZ = FIRMWARE_DIR / "build" / "host" / "codec_fuzz"

TOOLS = ("make", "gcc", "g++", "avr-gcc", "avr-g++", "avr-objcopy", "avr-objdump", "pkg-config")


def build_all() -> None:
    """Build firmware, host codec and harness with make; fail loudly when tools are missing."""
    missing = [t for t in TOOLS if shutil.which(t) is None]
    if missing:
        pytest.fail(f"tools for the firmware tests are missing: {', '.join(missing)}. Install the Debian packages "
                    "gcc-avr avr-libc binutils-avr arduino-core-avr simavr libsimavr-dev libsimavrparts1 "
                    "libelf-dev (bash scripts/test.sh does).", pytrace=False)
    for target in (["-C", str(FIRMWARE_DIR), "all"], ["-C", str(HIL_DIR), "all"]):
        r = subprocess.run(["make", "-s", *target], capture_output=True, text=True)
        if r.returncode != 0:
            pytest.fail(f"make {' '.join(target)} failed:\n{r.stdout}\n{r.stderr}", pytrace=False)


@dataclasses.dataclass
class PinLog:
    edges: dict[str, list[tuple[int, int]]]
    hx711: list[tuple[int, int, int]]
    uart_rx: list[tuple[int, int]]
    uart_tx: list[tuple[int, int]] = dataclasses.field(default_factory=list)

    @classmethod
    def read(cls, path: Path) -> "PinLog":
        return cls.read_lines(Path(path).read_text().splitlines())

    @classmethod
    def read_lines(cls, lines) -> "PinLog":
        edges: dict[str, list[tuple[int, int]]] = {}
        hx: list[tuple[int, int, int]] = []
        rx: list[tuple[int, int]] = []
        tx: list[tuple[int, int]] = []
        for line in lines:
            parts = line.split()
            if not parts or parts[0].startswith("#"):
                continue
            if parts[0] == "E" and len(parts) == 4:
                edges.setdefault(parts[2], []).append((int(parts[1]), int(parts[3])))
            elif parts[0] == "H" and len(parts) == 4:
                hx.append((int(parts[1]), int(parts[2]), int(parts[3])))
            elif parts[0] == "U" and len(parts) == 3:
                rx.append((int(parts[1]), int(parts[2])))
            elif parts[0] == "T" and len(parts) == 3:
                tx.append((int(parts[1]), int(parts[2])))
        return cls(edges, hx, rx, tx)

    def arrival(self, wire: bytes) -> int:
        """Cycle at which the last byte of the (last) occurrence of ``wire`` reached the board."""
        data = bytes(b for _, b in self.uart_rx)
        i = data.rfind(wire)
        if i < 0:
            raise AssertionError(f"{wire.hex()} never reached the board")
        return self.uart_rx[i + len(wire) - 1][0]

    def sent_frames(self) -> list[tuple[int, bytes]]:
        """The board's valid frames (``uart_tx``, decoded): (cycle its START byte went out, data block).
        The board wrote a frame before that cycle, so it had acted on the request a reply answers."""
        dec, out, start = codec.FrameDecoder(), [], 0
        for cycle, b in self.uart_tx:
            if b == codec.START:
                start = cycle
            r = dec.feed_byte(b)
            if isinstance(r, bytes):
                out.append((start, r))
        return out

    def pulses(self, pin: str) -> list[tuple[int, int]]:
        """High pulses of ``pin``: (rising-edge cycle, width in cycles)."""
        out = []
        rise = None
        for cycle, level in self.edges.get(pin, []):
            if level and rise is None:
                rise = cycle
            elif not level and rise is not None:
                out.append((rise, cycle - rise))
                rise = None
        return out

    def high_at_end(self, pin: str) -> bool:
        e = self.edges.get(pin, [])
        return bool(e and e[-1][1])


#: One 8N1 character at the firmware's 115200 baud, in cycles (10 bits).
CHAR_CYCLES = F_CPU * 10 // 115200


class Board:
    """A running board: ``url`` for Device, ``log()`` for its pins, ``close()``.

    ``rx_char_cycles``: the pin log stamps a host frame's bytes (``U`` lines) when they enter the
    board's receiver; byte i of the frame is received ``(i + 1) * rx_char_cycles`` later.
    """

    kind = ""
    url = ""
    rx_char_cycles = 0

    def log(self) -> PinLog:
        raise NotImplementedError

    def close(self) -> None:
        pass


class SimavrBoard(Board):
    kind = "simavr"
    # uart_pty hands simavr's UART a whole frame at once (one U cycle for all its bytes); the
    # UART then receives them one per character time, as the real one does.
    rx_char_cycles = CHAR_CYCLES

    def __init__(self, elf: Path, log_path: Path, hx711: bool = False, speed: float = 1.0):
        self.log_path = log_path
        cmd = [str(HARNESS), str(elf), "--log", str(log_path), "--speed", str(speed)]
        if hx711:
            cmd.append("--hx711")
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, bufsize=0)
        self.url = self._read_pty(timeout=10.0)

    def _read_pty(self, timeout: float) -> str:
        deadline = time.monotonic() + timeout
        buf = b""
        fd = self.proc.stdout.fileno()
        while time.monotonic() < deadline:
            ready, _, _ = select.select([fd], [], [], 0.1)
            if ready:
                chunk = os.read(fd, 4096)
                if not chunk:
                    break
                buf += chunk
                for line in buf.decode(errors="replace").splitlines():
                    if line.startswith("PTY "):
                        return line.split()[1]
            if self.proc.poll() is not None:
                break
        self.close()
        err = self.proc.stderr.read().decode(errors="replace") if self.proc.stderr else ""
        pytest.fail(f"simavr harness printed no PTY line; stdout {buf!r}; stderr {err}", pytrace=False)

    def log(self) -> PinLog:
        time.sleep(0.05)  # the harness flushes its log every 20 simulated ms
        return PinLog.read(self.log_path)

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        for f in (self.proc.stdout, self.proc.stderr):
            if f:
                f.close()


class TwinBoard(Board):
    kind = "twin"

    def __init__(self, log_path: Path, rig: bool = False):
        self.log_path = log_path
        self.url = f"sim://?log={log_path}" + ("&rig=1&hx711=pattern" if rig else "")

    def log(self) -> PinLog:
        return PinLog.read(self.log_path)
