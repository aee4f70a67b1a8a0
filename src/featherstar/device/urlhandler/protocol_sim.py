"""``sim://`` for pyserial: a serial port whose other end is the featherstar board twin.

Registered by importing featherstar.device (it appends ``featherstar.device.urlhandler`` to
``serial.protocol_handler_packages``). Options: see featherstar.device.twin; the feather is
p* (featherstar.design.presets.P_STAR) unless width_mm / length_mm say otherwise.
"""

from __future__ import annotations

import math
import threading
import time
from typing import TypedDict

from serial.serialutil import PortNotOpenError, SerialBase, SerialException, to_bytes

from featherstar.device.twin import FeatherThrust, TwinBoard
from featherstar.device.twin.eeprom import OFF, EepromFileError, default_path
from featherstar.device.twin.options import SimOptionError, parse_url


class SimPortError(SerialException, ValueError):
    """A ``sim://`` URL the twin cannot open: a bad option or EEPROM file (also a ValueError)."""


def _load_model(path: str | None):
    """The checked model file of the ``model`` option, or None (SimOptionError naming the file)."""
    if path is None:
        return None
    from featherstar.model.modelfile import load_model

    try:
        return load_model(path)
    except (OSError, ValueError) as exc:
        raise SimOptionError(f"sim:// option model: {exc}") from None


class _BoardOptions(TypedDict):
    """TwinBoard's keyword arguments from the URL (all but the log file, opened later)."""

    rig: bool
    seed: int
    hx711: str
    thrust: FeatherThrust
    noise_n: float
    counts_per_newton: float
    eeprom: str | None


class Serial(SerialBase):
    """A port onto a TwinBoard whose clock follows the wall clock (times ``speed``), or, with
    ``clock=virtual``, advances only while the host waits on the port.

    ``host_clock()`` [s] is the time the host should measure its own timeouts and durations in
    (``featherstar.device.Device`` does): the wall clock for ``clock=real``; the board's time for
    ``clock=virtual``, where a blocking ``read`` moves the board to its next job (servo frame,
    conversion, pulse end, watchdog) until the bytes asked for have arrived or the read's timeout
    has passed on the board's clock, without sleeping. Nothing the host computes meanwhile costs
    board time, so a run is the same on any machine and load.

    Thread-safe as a serial port is: a reader and a writer thread may share it (one lock between
    the board and its receive buffer; a blocking ``read`` lets go of it while it waits). The
    board's own preparation (the feather simulation behind the rig's load cell) is kept off its
    clock, so a slow host (a cold numba cache, a loaded machine) cannot make it miss a heartbeat.
    """

    is_open: bool  # set by SerialBase (untyped here); declared so that mypy knows its type

    def open(self) -> None:
        if self.is_open:
            raise SerialException("port is already open")
        if self._port is None:
            raise SerialException("port must be configured before it can be used")
        try:
            opts = parse_url(self.port)
            model = _load_model(opts.model)
            eeprom = default_path(opts.rig) if opts.eeprom is None else (None if opts.eeprom == OFF else opts.eeprom)
            board_kw = _BoardOptions(rig=opts.rig, seed=opts.seed, hx711=opts.hx711,
                                     thrust=FeatherThrust(width=opts.width, length=opts.length, model=model),
                                     noise_n=opts.noise_n, counts_per_newton=opts.counts_per_newton,
                                     eeprom=eeprom)
        except SimOptionError as exc:
            raise SimPortError(str(exc)) from exc
        try:
            self._log = open(opts.log, "a", encoding="ascii") if opts.log else None
        except OSError as exc:
            raise SimPortError(f"sim:// option log: cannot open {opts.log!r} for writing: {exc}") from exc
        try:
            self.board = TwinBoard(log_file=self._log, **board_kw)
        except EepromFileError as exc:
            if self._log:
                self._log.close()
            raise SimPortError(str(exc)) from exc
        self._speed = opts.speed
        self._virtual = opts.clock == "virtual"
        self._lock = threading.RLock()
        self._t0 = time.monotonic()
        self._buf = bytearray()
        self.is_open = True
        self.reset_input_buffer()

    def host_clock(self) -> float:
        """The host's time [s] for this port: the wall clock, or the board's own (``clock=virtual``)."""
        return self.board.now if self._virtual else time.monotonic()

    def _board_time(self) -> float:
        """Board time [s]: wall time since the open less the board's own off-clock work, times
        speed; with a virtual clock, where the board already is (only ``read`` moves it)."""
        if self._virtual:
            return self.board.now
        return (time.monotonic() - self._t0 - self.board.off_clock_s) * self._speed

    def _pump(self) -> None:
        with self._lock:
            self._buf += self.board.advance(self._board_time())

    def close(self) -> None:
        if self.is_open:
            with self._lock:
                if self._log:
                    self._log.close()
                self.is_open = False

    def _reconfigure_port(self) -> None:
        pass

    @property
    def in_waiting(self) -> int:
        if not self.is_open:
            raise PortNotOpenError()
        with self._lock:
            self._pump()
            return len(self._buf)

    def read(self, size: int = 1) -> bytes:
        if not self.is_open:
            raise PortNotOpenError()
        if self._virtual:
            return self._read_virtual(size)
        deadline = None if self._timeout is None else time.monotonic() + self._timeout
        while True:
            with self._lock:
                if not self.is_open:
                    raise PortNotOpenError()
                self._pump()
                if len(self._buf) >= size or (deadline is not None and time.monotonic() >= deadline):
                    out = bytes(self._buf[:size])
                    del self._buf[:size]
                    return out
            time.sleep(0.001)

    def _read_virtual(self, size: int) -> bytes:
        """``read`` on the virtual clock: step the board from job to job until ``size`` bytes are
        in or the timeout has passed in board time (a timeout of None waits as long as it takes)."""
        with self._lock:
            deadline = math.inf if self._timeout is None else self.board.now + self._timeout
            while True:
                self._buf += self.board.advance(self.board.now)
                if len(self._buf) >= size or self.board.now >= deadline:
                    out = bytes(self._buf[:size])
                    del self._buf[:size]
                    return out
                self._buf += self.board.advance(min(deadline, self.board.next_time()))

    def write(self, data) -> int:
        if not self.is_open:
            raise PortNotOpenError()
        data = to_bytes(data)
        with self._lock:
            if not self.is_open:
                raise PortNotOpenError()
            self._pump()
            self._buf += self.board.receive(data)
        return len(data)

    def flush(self) -> None:
        pass

    def reset_input_buffer(self) -> None:
        if not self.is_open:
            raise PortNotOpenError()
        with self._lock:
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
