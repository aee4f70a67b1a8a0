"""``sim://`` for pyserial: a serial port whose other end is the featherstar board twin.

Registered by importing featherstar.device (it appends ``featherstar.device.urlhandler`` to
``serial.protocol_handler_packages``). Options: see featherstar.device.twin; the feather is
p* (featherstar.design.presets.P_STAR) unless width_mm / length_mm say otherwise.
"""

from __future__ import annotations

import time
import urllib.parse

from serial.serialutil import PortNotOpenError, SerialBase, SerialException, to_bytes

from featherstar.design.presets import P_STAR
from featherstar.device.twin import FeatherThrust, TwinBoard


class Serial(SerialBase):
    """A port onto a TwinBoard whose clock follows the wall clock (times ``speed``)."""

    def open(self) -> None:
        if self.is_open:
            raise SerialException("port is already open")
        if self._port is None:
            raise SerialException("port must be configured before it can be used")
        opts = self._parse(self.port)
        self._log = open(opts["log"], "a", encoding="ascii") if opts.get("log") else None
        thrust = FeatherThrust(width=float(opts["width_mm"]) / 1000 if "width_mm" in opts else P_STAR.width,
                               length=float(opts["length_mm"]) / 1000 if "length_mm" in opts else P_STAR.length)
        kwargs = {}
        if "counts_per_newton" in opts:
            kwargs["counts_per_newton"] = float(opts["counts_per_newton"])
        self.board = TwinBoard(rig=opts.get("rig", "0") in ("1", "true", "yes"), seed=int(opts.get("seed", 0)),
                               hx711=opts.get("hx711", "model"), thrust=thrust,
                               noise_n=float(opts.get("noise_n", 0.002)), log_file=self._log,
                               eeprom=opts.get("eeprom") or None, **kwargs)
        self._speed = float(opts.get("speed", 1.0))
        if not self._speed > 0:
            raise SerialException(f"sim:// speed must be > 0, got {self._speed}")
        self._t0 = time.monotonic()
        self._buf = bytearray()
        self.is_open = True
        self.reset_input_buffer()

    @staticmethod
    def _parse(url: str) -> dict[str, str]:
        parts = urllib.parse.urlsplit(url)
        if parts.scheme != "sim":
            raise SerialException(f"expected a sim:// URL, got {url!r}")
        known = {"rig", "seed", "speed", "log", "hx711", "width_mm", "length_mm", "noise_n", "counts_per_newton",
                 "eeprom"}
        opts = {}
        for key, values in urllib.parse.parse_qs(parts.query, keep_blank_values=True).items():
            if key not in known:
                raise SerialException(f"unknown sim:// option {key!r}; known: {sorted(known)}")
            opts[key] = values[-1]
        if opts.get("hx711", "model") not in ("model", "pattern"):
            raise SerialException(f"sim:// hx711 must be 'model' or 'pattern', got {opts['hx711']!r}")
        return opts

    def _board_time(self) -> float:
        return (time.monotonic() - self._t0) * self._speed

    def _pump(self) -> None:
        self._buf += self.board.advance(self._board_time())

    def close(self) -> None:
        if self.is_open and self._log:
            self._log.close()
        self.is_open = False

    def _reconfigure_port(self) -> None:
        pass

    @property
    def in_waiting(self) -> int:
        if not self.is_open:
            raise PortNotOpenError()
        self._pump()
        return len(self._buf)

    def read(self, size: int = 1) -> bytes:
        if not self.is_open:
            raise PortNotOpenError()
        deadline = None if self._timeout is None else time.monotonic() + self._timeout
        while True:
            self._pump()
            if len(self._buf) >= size or (deadline is not None and time.monotonic() >= deadline):
                out = bytes(self._buf[:size])
                del self._buf[:size]
                return out
            time.sleep(0.001)

    def write(self, data) -> int:
        if not self.is_open:
            raise PortNotOpenError()
        data = to_bytes(data)
        self._pump()
        self._buf += self.board.receive(data)
        return len(data)

    def flush(self) -> None:
        pass

    def reset_input_buffer(self) -> None:
        if not self.is_open:
            raise PortNotOpenError()
        self._pump()
        self._buf.clear()

    def reset_output_buffer(self) -> None:
        pass

    @property
    def out_waiting(self) -> int:
        return 0

    def _update_break_state(self) -> None:
        pass

    def _update_rts_state(self) -> None:
        pass

    def _update_dtr_state(self) -> None:
        pass

    @property
    def cts(self) -> bool:
        return True

    @property
    def dsr(self) -> bool:
        return True

    @property
    def ri(self) -> bool:
        return False

    @property
    def cd(self) -> bool:
        return True
