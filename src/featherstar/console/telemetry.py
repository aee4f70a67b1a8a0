"""What a console session knows of its board and its pages: the state pages read, under one lock.

:class:`Telemetry` holds everything guarded by the session's state lock (``lock``): the board's
HELLO (``info``) and last STATUS (``status``), the link's state (``link``: closed / connected /
silent / down) and its times, the board's uptime [ms], resets and WATCHDOG events seen, the strokes
set on each layer, the emergency stop, the pages (``clients``, ``controller``) and programs
(``holders``) that feed the link, the current arming, the controller presets (rise, fall, hold)
[s], the event log and the load-cell samples.

Samples are kept as ``(id, t_board [s], thrust [N], cycle)``: ``id`` counts up from 1 (a page asks
for those after its cursor), ``t_board`` is the board's microsecond clock unwrapped over its 32-bit
wrap, ``thrust`` is the raw counts over ``counts_per_newton``. The mean thrust of the last complete
stroke cycle is ``cycle_mean_N`` (of cycle ``cycle_mean_of``). Log entries are dicts with ``id``,
``t`` (host wall clock [s]), ``kind``, ``board_ms`` (the board's uptime then, None when unknown) and
``text``.

The lock is never held during I/O, so a page's view (:meth:`Telemetry.snapshot`) never waits for
the board. The recorder gets every note, every sample and the board's STATUS (at most every
``STATUS_RECORD_INTERVAL``, and whenever its flags or slots change).
"""

from __future__ import annotations

import collections
import dataclasses
import logging
import math
import threading
import time
from collections.abc import Callable
from typing import Any

from featherstar.console.recorder import Recorder
from featherstar.device import protocol as P

log = logging.getLogger("featherstar.console.session")  # the session's log, as before the split

#: Record the board's STATUS at most this often [s] (and whenever its flags or slots change).
STATUS_RECORD_INTERVAL = 0.2
#: Seconds of load-cell history kept for the page's plot.
PLOT_HISTORY_S = 20.0


@dataclasses.dataclass
class Arming:
    """An ARM the board accepted: its window [s] from ``at`` (host monotonic [s]), the board's
    ``token`` (never leaves the host) and the one-time ``code`` only the arming page received."""
    layer: int
    slot: int
    token: int
    window_s: float
    at: float
    code: str
    client: str


@dataclasses.dataclass
class Client:
    """A page: when it connected and when its last heartbeat came (host monotonic [s])."""
    id: str
    connected: float
    heartbeat: float


class Telemetry:
    """The state pages read, guarded by ``lock``.

    Args:
        recorder: where notes, samples and statuses go (None: not recorded).
        counts_per_newton: load-cell calibration for the thrust [N].
        layout: slot angles [deg] per layer, for the top view (:func:`slot_layout`).
        port: the board's address, as the page shows it.
        page_timeout: a controlling page silent this long no longer feeds the link [s].
    """

    def __init__(self, recorder: Recorder | None, *, counts_per_newton: float, layout: list[list[float]], port: str,
                 page_timeout: float):
        self.lock = threading.RLock()
        self.recorder = recorder
        self.counts_per_newton = counts_per_newton
        self.layout = layout
        self.port = port
        self.page_timeout = page_timeout
        self.presets: dict[int, tuple[float, float, float]] = {}
        self.preset_error: str | None = None
        self.info: P.HelloInfo | None = None
        self.status: P.BoardStatus | None = None
        self.link = "closed"
        self.last_contact: float | None = None
        self.uptime_ms: int | None = None
        self._uptime_at = 0.0
        self.silent_since: float | None = None
        self.resets = 0
        self.watchdog_events = 0
        self.estop = False
        #: emergency stops pressed so far: a CLEAR unlocks the console only if none came meanwhile
        self.estop_presses = 0
        self.strokes: dict[int, dict | None] = {1: None, 2: None}
        self.clients: dict[str, Client] = {}
        self.controller: str | None = None
        self.holders: set[str] = set()
        self.arming: Arming | None = None
        self._log: collections.deque[dict] = collections.deque(maxlen=2000)
        self._log_id = 0
        self._samples: collections.deque[tuple[int, float, float, int]] = collections.deque(maxlen=4000)
        self._sample_id = 0
        self._t_us_base = 0
        self._t_us_last: int | None = None
        self._cycle_acc: tuple[int, float, int] | None = None
        self.cycle_mean_N: float | None = None
        self.cycle_mean_of: int | None = None
        self._status_recorded: tuple[float, P.BoardStatus | None] = (0.0, None)

    # ---- pages -----------------------------------------------------------------------
    def role(self, client: str) -> str:
        with self.lock:
            return "controller" if self.controller == client else "viewer"

    def fed(self) -> bool:
        """Whether the host keeps the board's watchdog fed now."""
        with self.lock:
            if self.holders:
                return True
            c = self.clients.get(self.controller) if self.controller else None
            return c is not None and time.monotonic() - c.heartbeat < self.page_timeout

    # ---- the board -------------------------------------------------------------------
    def connected(self, info: P.HelloInfo, st: P.BoardStatus, uptime_ms: int, now: float) -> None:
        """A (re)opened link: the board's HELLO, STATUS and uptime [ms] at ``now``."""
        with self.lock:
            self.info, self.status, self.link, self.last_contact = info, st, "connected", now
            self.uptime_ms, self._uptime_at = uptime_ms, now
            if st.estop:  # a board found latched (before a reset, or by another host)
                self.estop = True
            self._t_us_last = None

    def update_status(self, info: P.HelloInfo | None, st: P.BoardStatus, uptime_ms: int | None,
                      now: float) -> tuple[P.BoardStatus | None, bool]:
        """File a STATUS (and the uptime [ms], if polled) read at ``now``; drop an arming whose
        window passed. Returns the previous status and whether the board restarted (its HELLO
        changed, or its uptime went back)."""
        reset = False
        with self.lock:
            old, self.status, self.last_contact = self.status, st, now
            if info is not self.info and self.info is not None:
                reset = True
            self.info = info
            if st.estop:  # the board's latch (pressed here, by another host, or from before a reset)
                self.estop = True
            if uptime_ms is not None:
                if self.uptime_ms is not None and uptime_ms < self.uptime_ms + (now - self._uptime_at) * 1000 - 2000:
                    reset = True
                self.uptime_ms, self._uptime_at = uptime_ms, now
            if self.arming is not None and now - self.arming.at > self.arming.window_s:
                self.arming = None
        return old, reset

    def board_reset(self) -> None:
        """The board restarted: its strokes (kept, marked not on the board), arming and uptime are gone."""
        with self.lock:
            self.resets += 1
            self.arming = None
            self.strokes = {k: (dict(v, on_board=False) if v else None) for k, v in self.strokes.items()}
            self.uptime_ms = None

    def watchdog_event(self) -> None:
        with self.lock:
            self.watchdog_events += 1
            self.arming = None

    def record_status(self, st: P.BoardStatus, uptime_ms: int | None, now: float) -> None:
        """Record a polled STATUS if its flags or slots changed or ``STATUS_RECORD_INTERVAL`` passed."""
        if self.recorder is not None:
            last, last_st = self._status_recorded
            changed = last_st is None or _flags(last_st) != _flags(st)
            if changed or now - last >= STATUS_RECORD_INTERVAL:
                self.recorder.write("status", mono=now, status=st.as_dict(), uptime_ms=uptime_ms)
                self._status_recorded = (now, st)

    def add_samples(self, samples: list[P.Sample], now: float) -> None:
        """File load-cell samples (read at host time ``now``) for the plot and the cycle mean."""
        if not samples:
            return
        cpn = self.counts_per_newton
        with self.lock:
            for s in samples:
                if self._t_us_last is not None and s.t_us < self._t_us_last:
                    self._t_us_base += 1 << 32
                self._t_us_last = s.t_us
                t_board = (self._t_us_base + s.t_us) / 1e6
                thrust = s.value / cpn
                self._sample_id += 1
                self._samples.append((self._sample_id, t_board, thrust, s.cycle))
                if s.running:
                    acc = self._cycle_acc
                    if acc is not None and acc[0] != s.cycle:
                        if acc[2]:
                            self.cycle_mean_N, self.cycle_mean_of = acc[1] / acc[2], acc[0]
                        acc = None
                    acc = (s.cycle, (acc[1] if acc else 0.0) + thrust, (acc[2] if acc else 0) + 1)
                    self._cycle_acc = acc
                else:
                    self._cycle_acc = None
        if self.recorder is not None:
            for s in samples:
                self.recorder.write("sample", mono=now, n=s.n, t_us=s.t_us, counts=s.value,
                                    thrust_N=s.value / cpn, cycle=s.cycle, phase_ms=s.phase_ms, running=s.running)

    # ---- the log ---------------------------------------------------------------------
    def note(self, kind: str, text: str, *, mono: float | None = None, record: bool = True, **fields: Any) -> dict:
        mono = time.monotonic() if mono is None else mono
        with self.lock:
            self._log_id += 1
            board_ms = None
            if self.uptime_ms is not None:
                board_ms = int(self.uptime_ms + (mono - self._uptime_at) * 1000)
            entry = {"id": self._log_id, "t": time.time() - (time.monotonic() - mono), "kind": kind,
                     "board_ms": board_ms, "text": text}
            self._log.append(entry)
        if kind == "error":
            log.warning("%s", text)
        else:
            log.info("%s", text)
        if record and self.recorder is not None:
            rk = {"info": "link", "error": "link"}.get(kind, kind)
            self.recorder.write(rk, mono=mono, text=text, board_ms=board_ms, **fields)
        return entry

    def log_since(self, cursor: int) -> list[dict]:
        with self.lock:
            return [e for e in self._log if e["id"] > cursor]

    def samples_since(self, cursor: int) -> list[tuple[int, float, float, int]]:
        with self.lock:
            return [s for s in self._samples if s[0] > cursor]

    # ---- the view --------------------------------------------------------------------
    def snapshot(self, client: str | None, *, watchdog_ms: int, mission: Callable[[], dict]) -> dict:
        """The state pages show (no secrets: the board's arming token never leaves the host).
        ``mission`` gives the page's mission state (called under the lock)."""
        now = time.monotonic()
        with self.lock:
            st, info, arming = self.status, self.info, self.arming
            detached = set(st.detached) if st else set()
            slots = []
            for layer, angles in enumerate(self.layout, start=1):
                row = []
                for slot, angle in enumerate(angles, start=1):
                    state = ("detached" if (layer, slot) in detached else
                             "armed" if arming and (arming.layer, arming.slot) == (layer, slot) else "attached")
                    row.append({"slot": slot, "angle_deg": angle, "state": state})
                slots.append(row)
            layers = []
            for i in range(P.N_LAYERS):
                ls = st.layers[i] if st else None
                layers.append({"layer": i + 1, "running": bool(st and (i + 1) in st.running_layers),
                               "stroke": self.strokes[i + 1],
                               "cycle": ls.cycle if ls else None, "phase_ms": ls.phase_ms if ls else None,
                               "angle_deg": ls.angle_deg if ls else None, "pulse_us": ls.pulse_us if ls else None})
            c = self.clients.get(self.controller) if self.controller else None
            return {
                "type": "state",
                "t": time.time(),
                "role": "controller" if client is not None and client == self.controller else "viewer",
                "controlled": self.controller is not None,
                "pages": len(self.clients),
                "link": {
                    "state": self.link, "port": self.port, "fed": self.fed(),
                    "heartbeat_age_s": None if self.last_contact is None else now - self.last_contact,
                    "page_heartbeat_age_s": None if c is None else now - c.heartbeat,
                    "silent_s": None if self.silent_since is None else now - self.silent_since,
                    "watchdog_ms": watchdog_ms,
                    "watchdog_tripped": bool(st and st.watchdog_tripped),
                    "watchdog_trips": st.watchdog_trips if st else None,
                    "watchdog_events": self.watchdog_events,
                    "resets": self.resets,
                    "uptime_ms": (None if self.uptime_ms is None
                                  else int(self.uptime_ms + (now - self._uptime_at) * 1000)),
                    "firmware": ".".join(map(str, info.firmware)) if info else None,
                    "protocol": f"{info.protocol[0]}.{info.protocol[1]}" if info else None,
                    "rig": bool(info and info.rig),
                },
                "layers": layers,
                "slots": slots,
                "armed": None if arming is None else {
                    "layer": arming.layer, "slot": arming.slot,
                    "window_left_s": max(0.0, arming.window_s - (now - arming.at))},
                "estop": self.estop,
                "solenoid_on": bool(st and st.solenoid_on),
                "cooling": bool(st and st.cooling),
                "board_time_ms": st.time_ms if st else None,
                "presets": {str(k): {"rise_s": v[0], "fall_s": v[1], "hold_s": v[2]} for k, v in self.presets.items()},
                "preset_error": self.preset_error,
                "rig": {"cycle_mean_N": self.cycle_mean_N, "cycle": self.cycle_mean_of} if info and info.rig else None,
                "mission": mission(),
            }


def _flags(st: P.BoardStatus) -> tuple:
    return (st.running, st.armed, st.solenoid_on, st.watchdog_tripped, st.cooling, st.running_layers, st.detached)


def slot_layout(robot: str) -> list[list[float]]:
    """Slot angles [deg] of each layer of ``robot`` (file or preset), for the top view."""
    from featherstar.robot.description import load_robot

    r = load_robot(robot)
    out = [[round(math.degrees(s.angle), 3) for s in layer.slots] for layer in r.layers]
    if len(out) != P.N_LAYERS or any(len(a) != P.N_SLOTS for a in out):
        raise ValueError(f"robot {robot!r} has {[len(a) for a in out]} slots per layer; the board drives "
                         f"{P.N_LAYERS} layers of {P.N_SLOTS}")
    return out
