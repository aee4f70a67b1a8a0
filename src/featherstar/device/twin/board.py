"""The twin board's state machine on a simulated clock: frames, pulses, watchdog, solenoids, samples."""

from __future__ import annotations

import math
import struct
import time
from typing import Callable, TextIO

import numpy as np

from featherstar.device import limits as L
from featherstar.device import protocol as P
from featherstar.device.hx711 import DEFAULT_COUNTS_PER_NEWTON
from featherstar.device.twin import commands
from featherstar.device.twin.clock import Clock
from featherstar.device.twin.eeprom import load_eeprom, store_eeprom
from featherstar.device.twin.loadcell import LoadCell, Tare
from featherstar.device.twin.pinlog import SERVO_PINS, SOLENOID_PINS, PinLog
from featherstar.device.twin.settings import BoardServo, BoardStroke
from featherstar.device.twin.thrust import FeatherThrust
from featherstar.device.twin.wire import Wire

FRAME_S = L.SERVO_FRAME_US * 1e-6
#: The HX711's conversion period at 80 samples/s (RATE pin high) [s].
SAMPLE_PERIOD_S = 1.0 / 80.0

#: EVENT BOOT's argument, the ATmega328P's MCUSR reset flags: PORF (power-on), as the firmware
#: reports a start in simavr; the twin's board is switched on when its port opens.
RESET_FLAGS = 0x01

ThrustFn = Callable[[BoardStroke, float], float]
#: Wall time [s] one receive/advance call may take on the board's clock. A board handles a
#: request in well under a millisecond and the twin's normal work per call (a request, or the
#: frames and samples since the last call) takes below that; beyond it the twin is computing
#: something a board never does (the rig's feather simulation: 1-2 s on a cold numba cache, the
#: first stroke evaluation's import and compile), which must not run the board's clock on and
#: trip its watchdog.
TWIN_BUDGET_S = 0.005


class TwinBoard:
    """The board's state machine on a simulated clock ``now`` [s] since boot.

    ``receive(bytes)`` takes host bytes at the current time and returns the board's reply
    bytes; ``advance(t)`` runs the clock to ``t`` and returns what the board sent meanwhile
    (samples, events). ``thrust(stroke, t_in_stroke)`` [N] feeds the rig's load cell; a thrust
    with a ``prepare(stroke)`` method gets it when SET_STROKE arrives. ``off_clock_s`` [s]: wall
    time the twin itself spent computing in ``receive`` or ``advance`` beyond TWIN_BUDGET_S per
    call (a feather simulation, a first compile or import); a wall-clock driver leaves it out of
    the board's time, which a board would never have spent.
    ``eeprom``: the file of the detached set (None: nothing stored); EepromFileError if it is
    not the twin's.
    """

    def __init__(self, *, rig: bool = False, seed: int = 0, hx711: str = "model",
                 thrust: ThrustFn | None = None, noise_n: float = 0.002,
                 counts_per_newton: float = DEFAULT_COUNTS_PER_NEWTON, log_file: TextIO | None = None,
                 eeprom: str | None = None):
        self.rig = rig
        self.thrust = thrust or FeatherThrust()
        self.cell = LoadCell(hx711, noise_n, counts_per_newton, np.random.default_rng(seed))
        self.tare = Tare()
        self.pins = PinLog(log_file)
        self.wire = Wire()
        self.clock = Clock()
        self.now = 0.0
        self.session = False
        self.strokes = [BoardStroke() for _ in range(L.N_LAYERS)]
        self.servos = [BoardServo() for _ in range(L.N_LAYERS)]
        self.next_ticks = [s.neutral_ticks() for s in self.servos]
        self._current_ticks: list[int] | None = None
        self.running_mask = 0
        self.start_frame = 0
        self.frames = 0  # frames begun
        self.watchdog_tripped = False
        self.watchdog_trips = 0
        self.off_clock_s = 0.0
        self.eeprom = eeprom
        self.detached, self.estop = load_eeprom(eeprom)
        self.armed_index = -1
        self.armed_token = 0
        self.armed_at = 0.0
        self.token_counter = L.TOKEN_SEED
        self.pulse_default_ms, self.pulse_max_ms = L.PULSE_DEFAULT_MS, L.PULSE_HARD_MAX_MS
        self.cooldown_ms, self.arm_window_ms, self.watchdog_ms = L.COOLDOWN_MS, L.ARM_WINDOW_MS, L.WATCHDOG_MS
        self.sol_index = -1
        self.sol_end = 0.0
        self.cool_end = 0.0
        self.cooldown_next = 0.0
        self.last_valid = 0.0
        self.wd_armed = False
        self.telemetry = False
        self.sample_no = 0
        self.clock.schedule(FRAME_S, "frame")
        if rig:
            self.clock.schedule(SAMPLE_PERIOD_S, "sample")
        self.wire.event(P.Event.BOOT, RESET_FLAGS)

    # ---- time ------------------------------------------------------------------------
    def advance(self, t: float) -> bytes:
        """Run the board to time ``t`` [s]; returns the bytes it sent meanwhile."""
        t0 = time.monotonic()
        try:
            return self._advance(t)
        finally:
            self._off_clock(time.monotonic() - t0)

    def _off_clock(self, spent: float) -> None:
        if spent > TWIN_BUDGET_S:
            self.off_clock_s += spent - TWIN_BUDGET_S

    def _due(self) -> tuple[float, float, float]:
        """Times [s] of the next watchdog trip, solenoid release and periodic job (inf: none)."""
        wd_time = self.last_valid + self.watchdog_ms / 1000 if self.wd_armed else math.inf
        sol_time = self.sol_end if self.sol_index >= 0 else math.inf
        return wd_time, sol_time, self.clock.next_time()

    def next_time(self) -> float:
        """Board time [s] of the next thing the board does by itself (a servo frame, a conversion,
        a pulse's end, the watchdog): where a virtual clock steps to."""
        return min(self._due())

    def _advance(self, t: float) -> bytes:
        while True:
            wd_time, sol_time, job_time = self._due()
            nxt = min(wd_time, sol_time, job_time)
            if nxt > t:
                break
            self.now = nxt
            if nxt == sol_time:
                self._solenoid_off()
            elif nxt == wd_time:
                self._watchdog_trip()
            elif self.clock.pop() == "frame":
                self._frame()
                self.clock.schedule(nxt + FRAME_S, "frame")
            else:
                self._sample()
                self.clock.schedule(nxt + SAMPLE_PERIOD_S, "sample")
        self.now = max(self.now, t)
        if self.armed_index >= 0 and (self.now - self.armed_at) * 1000 > self.arm_window_ms:
            self.armed_index = -1
        self.pins.flush()
        return self.wire.take()

    def receive(self, data: bytes) -> bytes:
        """Host bytes arriving at the current time; returns the board's answer bytes."""
        t0 = time.monotonic()
        try:
            self.pins.uart(self.now, data)
            for d in self.wire.requests(data):
                self._dispatch(d)
            return self.wire.take()
        finally:
            self._off_clock(time.monotonic() - t0)

    def _dispatch(self, d: bytes) -> None:
        seq, cmd, body = d[0], d[1], d[2:]
        self.last_valid = self.now
        if cmd == P.Cmd.ESTOP:  # as the firmware: acted on first, any body, with or without a session
            self.wire.last_seq, self.wire.last_cmd = seq, cmd
            self.estop_now()
            self.wire.reply(seq, cmd, P.Status.OK, b"")
            return
        if not self.wire.accept(seq, cmd):
            return
        try:
            known = P.Cmd(cmd)
        except ValueError:
            known = None
        try:
            if known is None:
                raise commands.Reject(P.Status.UNKNOWN_COMMAND)
            if known != P.Cmd.HELLO and not self.session:
                raise commands.Reject(P.Status.NO_SESSION)
            size = struct.calcsize(P.REQUEST[known])
            if len(body) != size:
                raise commands.Reject(P.Status.LENGTH, size)
            reply = commands.HANDLERS[known](self, seq, *struct.unpack(P.REQUEST[known], body))
            if reply is not None:
                self.wire.reply(seq, cmd, P.Status.OK, reply)
        except commands.Reject as rej:
            self.wire.reply(seq, cmd, rej.status, bytes([rej.detail & 0xFF]))

    def prepare_thrust(self, stroke: BoardStroke) -> None:
        """Compute the load cell's thrust for ``stroke`` now (SET_STROKE), before any START, so
        no stroke waits for it; the time it takes is off the board's clock (``receive``)."""
        prepare = getattr(self.thrust, "prepare", None)
        if prepare is not None:
            prepare(stroke)

    # ---- servos ----------------------------------------------------------------------
    @property
    def current_ticks(self) -> list[int]:
        """Pulses of the frame under way [ticks] (before the first frame: the next ones)."""
        return self.next_ticks if self._current_ticks is None else self._current_ticks

    def _frame(self) -> None:
        """A servo frame begins: the pulses set during the last frame go out, in layer order."""
        self.frames += 1
        t = self.now
        for i, ticks in enumerate(self.next_ticks):
            self.pins.set(SERVO_PINS[i], 1, t)
            t += ticks / (L.TICKS_PER_US * 1e6)
            self.pins.set(SERVO_PINS[i], 0, t)
        self._current_ticks = list(self.next_ticks)
        if self.running_mask:
            self.update_pulses(self.frames + 1)

    def stroke_time_ms(self, frame: int) -> int:
        """Stroke time [ms] at the start of frame ``frame`` (0 before the start)."""
        return 0 if frame < self.start_frame else (frame - self.start_frame) * (L.SERVO_FRAME_US // 1000)

    def _now_us(self) -> int:
        """Board time [us] as the firmware's micros() counts it: the float clock rounded, so that a
        sample due at k x 12.5 ms is stamped k x 12500 us however its float sum rounded."""
        return round(self.now * 1e6)

    def _stroke_time_ms(self) -> int:
        """Stroke time [ms] now, in whole milliseconds of the board's microsecond clock."""
        return max(0, self._now_us() - self.start_frame * L.SERVO_FRAME_US) // 1000

    def _stroke_time_s(self) -> float:
        """Stroke time now [s], between frames too (frame k began at k * 20 ms)."""
        return max(0.0, self.now - self.start_frame * FRAME_S)

    def update_pulses(self, frame: int) -> None:
        """Set the pulses of frame ``frame`` for the running layers."""
        t = self.stroke_time_ms(frame)
        for i in range(L.N_LAYERS):
            if self.running_mask & (1 << i):
                s = self.strokes[i]
                self.next_ticks[i] = self.servos[i].ticks(s, s.angle_deg(t))

    def stop_all(self) -> None:
        """Every stroke stopped, every servo to neutral, the host-silence watchdog off."""
        self.stop_layers((1 << L.N_LAYERS) - 1)

    def stop_layers(self, mask: int) -> None:
        """The layers of ``mask`` stopped, their servos to neutral from the next frame; the others
        run on. The host-silence watchdog is off once no layer runs."""
        for i in range(L.N_LAYERS):
            if mask & (1 << i):
                self.running_mask &= ~(1 << i)
                self.next_ticks[i] = self.servos[i].neutral_ticks()
        if not self.running_mask:
            self.wd_armed = False

    def estop_now(self) -> None:
        """The emergency stop (firmware: estop.cpp): every solenoid off, every servo to neutral from
        the next frame, arming dropped, the watchdog off; the latch set and stored."""
        self._all_solenoids_off()
        self.stop_all()
        self.armed_index = -1
        self.estop = True
        store_eeprom(self.eeprom, self.detached, self.estop)

    def flags(self) -> int:
        """STATUS's flag byte."""
        bits = ((self.running_mask, P.FLAG_RUNNING), (self.armed_index >= 0, P.FLAG_ARMED),
                (self.telemetry, P.FLAG_TELEMETRY), (self.sol_index >= 0, P.FLAG_SOLENOID_ON),
                (self.sol_index < 0 and self.now < self.cool_end, P.FLAG_COOLING),
                (self.watchdog_tripped, P.FLAG_WATCHDOG_TRIPPED), (self.tare.left, P.FLAG_TARE_BUSY),
                (self.estop, P.FLAG_ESTOP))
        return sum(flag for on, flag in bits if on)

    # ---- safety ----------------------------------------------------------------------
    def _watchdog_trip(self) -> None:
        self._all_solenoids_off()
        self.stop_all()
        self.armed_index = -1
        self.watchdog_tripped = True
        self.watchdog_trips = (self.watchdog_trips + 1) & 0xFF
        self.wire.event(P.Event.WATCHDOG, 0)

    def _all_solenoids_off(self) -> None:
        if self.sol_index >= 0:
            self.pins.set(SOLENOID_PINS[self.sol_index], 0, self.now)
            self.cool_end = self.now + self.cooldown_next
            self.sol_index = -1

    def _solenoid_off(self) -> None:
        done = self.sol_index
        self._all_solenoids_off()
        self.wire.event(P.Event.PULSE_DONE, done)

    # ---- load cell -------------------------------------------------------------------
    def _force(self) -> float:
        """The load on the cell now [N]: layer 1's thrust while it runs."""
        return float(self.thrust(self.strokes[0], self._stroke_time_s())) if self.running_mask & 1 else 0.0

    def _sample(self) -> None:
        n, raw = self.cell.convert(self._force)
        self.pins.hx711(self.now, n, raw)
        self.sample_no = (self.sample_no + 1) & 0xFFFF
        t_us = self._now_us() & 0xFFFFFFFF
        if self.tare.add(raw):
            self.wire.reply(self.tare.seq, P.Cmd.TARE, P.Status.OK, struct.pack(P.REPLY[P.Cmd.TARE], self.tare.offset))
        if not self.telemetry:
            return
        cycle = phase = 0
        if self.running_mask & 1:
            t = self._stroke_time_ms()
            period = self.strokes[0].period_ms
            cycle, phase = (t // period) & 0xFFFF, t % period
        body = struct.pack(P.SAMPLE, self.sample_no, t_us, raw - self.tare.offset, cycle, phase,
                           1 if self.running_mask else 0)
        self.wire.send_unsolicited(P.Msg.SAMPLE, P.Status.OK, body)
