"""The host's state machine of a console session: it owns the driver, and pages are views of it.

One thread (``_loop``) polls the board's STATUS at ``poll_interval`` while a page controls the
session (each poll is a valid frame, so it also feeds the board's watchdog), collects board events
and load-cell samples, notices resets (BOOT, or the uptime going back) and reconnects a lost link.
When no page controls it (the controlling page closed, or its heartbeats stopped for
``page_timeout``) and a stroke runs, the host sends nothing at all, so the board's watchdog stops
the stroke and cuts the solenoids within its period; the host only listens for the WATCHDOG event
(and checks once per watchdog period). Every command goes through the same driver calls as the CLI
(``featherstar.device.Device``), after the checks in ``featherstar.console.commands``.

Two locks: ``_io`` serialises the driver (the loop and commands), ``_state`` guards what pages
read, and is never held during I/O, so a page's view never waits for the board.
"""

from __future__ import annotations

import collections
import dataclasses
import hmac
import logging
import math
import secrets
import threading
import time
from collections.abc import Callable, Iterable
from typing import Any

from featherstar.console import commands as C
from featherstar.console.recorder import Recorder
from featherstar.console.refusals import Refused, board_reason
from featherstar.device import protocol as P
from featherstar.device.config import SafetyConfig
from featherstar.device.driver import Device
from featherstar.device.errors import DeviceError, DeviceRejected

log = logging.getLogger(__name__)

#: Record the board's STATUS at most this often [s] (and whenever its flags or slots change).
STATUS_RECORD_INTERVAL = 0.2
#: Seconds of load-cell history kept for the page's plot.
PLOT_HISTORY_S = 20.0
#: Longest wait of a mission for the background presets [s] (a few feather simulations; a cold
#: kernel cache compiles first, about 30 s).
PRESETS_WAIT_S = 60.0


def drain(device: Device) -> None:
    """Read what the board sent without sending anything (events and samples are filed by the
    driver). The driver has no public call for this; its ``_poll`` is the one that files them."""
    device._poll(0.0)


@dataclasses.dataclass
class _Arming:
    layer: int
    slot: int
    token: int
    window_s: float
    at: float
    code: str
    client: str


@dataclasses.dataclass
class _Client:
    id: str
    connected: float
    heartbeat: float


class ConsoleSession:
    """A session with one board, driven by pages (and missions).

    Args:
        url: the board (anything ``Device`` opens: a serial port, a pty, ``sim://``).
        recorder: where every command, reply, event, status and sample goes (None: not recorded).
        timeout: seconds to wait for each reply.
        poll_interval: seconds between STATUS polls while the link is fed [s].
        page_timeout: a controlling page silent this long no longer feeds the link [s] (1.5 s:
            a background browser tab fires its timers only once a second).
        counts_per_newton: load-cell calibration for the rig's thrust plot.
        robot: robot file or preset whose slot angles the top view draws.
        safety: detach and watchdog limits sent to the board at every (re)connect, so the host
            knows the watchdog period it relies on (default: the firmware's defaults).
        device_factory: builds the Device (tests substitute their own).
    """

    def __init__(self, url: str, *, recorder: Recorder | None = None, timeout: float = 1.0,
                 poll_interval: float = 0.05, page_timeout: float = 1.5, counts_per_newton: float | None = None,
                 robot: str = "paper", safety: SafetyConfig | None = None,
                 device_factory: Callable[..., Device] = Device):
        from featherstar.device.hx711 import DEFAULT_COUNTS_PER_NEWTON

        self.url = url
        self.recorder = recorder
        self.timeout = C.number("reply timeout", timeout, 0.01, 60.0, "s")
        self.poll_interval = C.number("poll interval", poll_interval, 0.01, 1.0, "s")
        self.page_timeout = C.number("page timeout", page_timeout, 0.1, 10.0, "s")
        self.counts_per_newton = float(counts_per_newton or DEFAULT_COUNTS_PER_NEWTON)
        self._factory = device_factory
        self._io = threading.RLock()
        self.state_lock = threading.RLock()
        self.device: Device | None = None
        self.layout = _layout(robot)
        self.robot = robot
        self.presets: dict[int, tuple[float, float, float]] = {}
        self.preset_error: str | None = None
        # state (under _state)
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
        self.strokes: dict[int, dict | None] = {1: None, 2: None}
        self.clients: dict[str, _Client] = {}
        self.controller: str | None = None
        self.holders: set[str] = set()
        self._arming: _Arming | None = None
        self._log: collections.deque[dict] = collections.deque(maxlen=2000)
        self._log_id = 0
        self._samples: collections.deque[tuple[int, float, float, int]] = collections.deque(maxlen=4000)
        self._sample_id = 0
        self._t_us_base = 0
        self._t_us_last: int | None = None
        self._cycle_acc: tuple[int, float, int] | None = None
        self.cycle_mean_N: float | None = None
        self.cycle_mean_of: int | None = None
        self._events_seen = 0
        self._status_recorded: tuple[float, P.BoardStatus | None] = (0.0, None)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._presets_thread: threading.Thread | None = None
        self.safety = safety or SafetyConfig()
        self._watchdog_ms = self.safety.watchdog_ms
        from featherstar.console.mission_run import ConsoleMissions

        self.missions = ConsoleMissions(self)

    # ---- life ------------------------------------------------------------------------
    def open(self, load_presets: bool = True) -> ConsoleSession:
        """Open the board (DeviceError if it cannot be reached) and start the loop thread.

        ``load_presets``: compute controller 3's preset in the background (feather simulations);
        a mission from the command line needs no presets and leaves it out, so that no simulation
        competes with its timing.
        """
        from featherstar.swim.experiments import CONTROLLERS

        # Controllers 1 and 2 of the source, as the report runs them.
        self.presets[1] = _stroke_preset(CONTROLLERS["controller 1"])
        self.presets[2] = _stroke_preset(CONTROLLERS["controller 2"])
        self._connect()
        if load_presets:
            self._presets_thread = threading.Thread(target=self._load_presets, name="console-presets", daemon=True)
            self._presets_thread.start()
        self._thread = threading.Thread(target=self._run, name="console-session", daemon=True)
        self._thread.start()
        return self

    def close(self) -> None:
        """Stop the loop; stop any stroke (neutral servos) and close the board and the record."""
        if self.missions.abort("the console is closing"):
            self.missions.join()
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        with self._io:
            if self.device is not None:
                try:
                    if self.status is None or self.status.running:
                        self.device.stop()
                        self.note("command", "STOP (console closing)", source="console")
                except DeviceError as exc:
                    self.note("error", f"STOP at close failed: {exc}")
                self._drain_events()
                self.device.close()
                self.device = None
        with self.state_lock:
            self.link = "closed"
        if self.recorder is not None:
            self.recorder.close()

    def __enter__(self) -> ConsoleSession:  # noqa: PYI034 - open() returns self
        return self.open()

    def __exit__(self, *exc) -> None:
        self.close()

    def _connect(self) -> None:
        d = self._factory(self.url, timeout=self.timeout)
        d.open()
        info = d.info
        if info is None:
            d.close()
            raise RuntimeError(f"the board at {self.url} opened without a HELLO reply (no board info)")
        try:
            d.set_safety(self.safety)
            st = d.status()
            up = d.heartbeat()
        except BaseException:
            d.close()
            raise
        with self._io:
            self.device = d
            self._events_seen = len(d.events)
            if info.rig:
                d.tare(16)
                d.telemetry(True)
        now = time.monotonic()
        with self.state_lock:
            self.info, self.status, self.link, self.last_contact = info, st, "connected", now
            self.uptime_ms, self._uptime_at = up, now
            self._t_us_last = None
        self.note("link", f"connected to {self.url}: protocol {info.protocol[0]}.{info.protocol[1]}, firmware "
                           f"{'.'.join(map(str, info.firmware))}{' (rig build)' if info.rig else ''}",
                   firmware=list(info.firmware), rig=info.rig)

    def wait_presets(self, timeout: float = PRESETS_WAIT_S) -> None:
        """Wait for the background preset computation (a mission waits before its clock starts:
        the simulations would otherwise compete with the events' timing)."""
        t = self._presets_thread
        if t is not None and t.is_alive():
            log.info("waiting for the controller presets before the mission starts")
            t.join(timeout)

    def _load_presets(self) -> None:
        """Controller 3 (the weakest grid controller) as the report chooses it: a few feather
        simulations, so in the background."""
        try:
            from featherstar.swim.experiments import controller3

            c3 = _stroke_preset(float(v) for v in controller3(False))
            with self.state_lock:
                self.presets[3] = c3
        except Exception as exc:  # noqa: BLE001 - the console still runs with custom strokes; the page says why
            log.warning("controller presets unavailable: %s", exc)
            with self.state_lock:
                self.preset_error = f"controller presets unavailable: {exc}"

    # ---- pages -----------------------------------------------------------------------
    def connect(self, client: str) -> str:
        """A page opened; it controls the session if nobody does. Returns its role."""
        now = time.monotonic()
        with self.state_lock:
            self.clients[client] = _Client(client, now, now)
            if self.controller is None:
                self.controller = client
        role = self.role(client)
        self.note("info", f"page {client} connected ({role})", source=client)
        return role

    def disconnect(self, client: str) -> None:
        """A page closed. If it controlled the session, its heartbeats stop with it."""
        with self.state_lock:
            self.clients.pop(client, None)
            was = self.controller == client
            if was:
                self.controller = None
                self._arming = None
        if was and self.missions.abort(f"the controlling page {client} left"):
            self.note("link", f"controlling page {client} left: its mission is aborted (every layer stopped)",
                       source=client)
        if was:
            self.note("link", f"controlling page {client} left: the host stops feeding the board, whose "
                               f"watchdog stops a running stroke within {self._watchdog_ms} ms", source=client)
        else:
            self.note("info", f"page {client} left", source=client)

    def role(self, client: str) -> str:
        with self.state_lock:
            return "controller" if self.controller == client else "viewer"

    def page_heartbeat(self, client: str) -> None:
        with self.state_lock:
            c = self.clients.get(client)
            if c is not None:
                c.heartbeat = time.monotonic()

    def hold(self, holder: str, on: bool) -> None:
        """A program (a mission) keeps the link fed without a page while ``on``."""
        with self.state_lock:
            (self.holders.add if on else self.holders.discard)(holder)

    def fed(self) -> bool:
        """Whether the host keeps the board's watchdog fed now."""
        with self.state_lock:
            if self.holders:
                return True
            c = self.clients.get(self.controller) if self.controller else None
            return c is not None and time.monotonic() - c.heartbeat < self.page_timeout

    # ---- the loop --------------------------------------------------------------------
    def _run(self) -> None:
        next_hb = 0.0
        next_try = 0.0
        while not self._stop.is_set():
            t0 = time.monotonic()
            try:
                if self.device is None:
                    if t0 >= next_try:
                        next_try = t0 + 1.0
                        try:
                            self._connect()
                            self._board_reset("the link was reopened")
                        except (DeviceError, OSError) as exc:
                            with self.state_lock:
                                self.link = "down"
                            log.debug("reconnect to %s failed: %s", self.url, exc)
                else:
                    self._tick(t0, t0 >= next_hb)
                    if t0 >= next_hb:
                        next_hb = t0 + 1.0
            except DeviceError as exc:
                self.note("error", f"link to {self.url} lost: {exc}")
                with self._io:
                    if self.device is not None:
                        self.device.close()
                        self.device = None
                with self.state_lock:
                    self.link, self._arming = "down", None
            self._stop.wait(max(0.0, self.poll_interval - (time.monotonic() - t0)))

    def _tick(self, now: float, uptime: bool) -> None:
        with self.state_lock:
            running = self.status is not None and self.status.running
            since = self.silent_since
        if running and not self.fed():
            # Silence: nothing goes to the board, so its watchdog takes over. Check once per
            # watchdog period (a poll is a frame, so it would feed the watchdog if sent more often).
            if since is None:
                with self.state_lock:
                    self.silent_since = since = now
                    self.link = "silent"
                self.note("link", "no page feeds the link: sending nothing, the board's watchdog will stop the stroke")
            with self._io:
                if self.device is None:
                    return
                drain(self.device)
                tripped = self._drain_events()
                if tripped or now - since > self._watchdog_ms / 1000 + 0.5:
                    self._poll_status(uptime=False)
                    with self.state_lock:
                        st = self.status
                        if st is None:
                            raise RuntimeError("the board's status is unknown right after polling it")
                        self.silent_since = None if not st.running else now
            return
        with self._io:
            if self.device is None:
                return
            self._poll_status(uptime)
        with self.state_lock:
            if self.silent_since is not None:
                self.silent_since = None
            self.link = "connected"

    def _poll_status(self, uptime: bool) -> None:
        d = self.device
        if d is None:
            raise RuntimeError(f"cannot poll the board at {self.url}: not connected")
        info = d.info
        st = d.status()
        up = d.heartbeat() if uptime else None
        now = time.monotonic()
        samples = d.take_samples()
        reset = self._drain_events()
        with self.state_lock:
            old, self.status, self.last_contact = self.status, st, now
            if info is not self.info and self.info is not None:
                reset = True
            self.info = info
            if up is not None:
                if self.uptime_ms is not None and up < self.uptime_ms + (now - self._uptime_at) * 1000 - 2000:
                    reset = True
                self.uptime_ms, self._uptime_at = up, now
            if self._arming is not None and now - self._arming.at > self._arming.window_s:
                self._arming = None
        self._add_samples(samples, now)
        if reset:
            self._board_reset("the board restarted")
        if self.recorder is not None:
            last, last_st = self._status_recorded
            changed = last_st is None or _flags(last_st) != _flags(st)
            if changed or now - last >= STATUS_RECORD_INTERVAL:
                self.recorder.write("status", mono=now, status=st.as_dict(), uptime_ms=up)
                self._status_recorded = (now, st)
        if old is not None and old.running and not st.running and not reset:
            log.debug("board stopped running")

    def _drain_events(self) -> bool:
        """File the driver's new board events in the log; True if one was WATCHDOG or BOOT."""
        d = self.device
        if d is None:
            return False
        new = d.events[self._events_seen:]
        self._events_seen = len(d.events)
        hit = False
        for when, code, arg in new:
            name = getattr(code, "name", str(code))
            texts: dict[int, str] = {
                P.Event.WATCHDOG: "WATCHDOG: no valid frame within the watchdog time; servos to neutral, "
                                  "solenoids off, arming dropped",
                P.Event.PULSE_DONE: f"PULSE_DONE: solenoid {arg} (layer {arg // P.N_SLOTS + 1} slot "
                                    f"{arg % P.N_SLOTS + 1}) off",
                P.Event.BOOT: f"BOOT: the board started (reset flags 0x{arg:02x})"}
            text = texts.get(code, f"{name} {arg}")
            self.note("event", text, mono=when, event=name, arg=arg)
            if code == P.Event.WATCHDOG:
                with self.state_lock:
                    self.watchdog_events += 1
                    self._arming = None
                hit = True
            elif code == P.Event.BOOT:
                hit = True
        return hit

    def _board_reset(self, why: str) -> None:
        with self.state_lock:
            self.resets += 1
            self._arming = None
            self.strokes = {k: (dict(v, on_board=False) if v else None) for k, v in self.strokes.items()}
            self.uptime_ms = None
        self.note("link", f"{why}: its session, strokes and arming are gone (the driver handshook again); "
                           "set the strokes again")
        d = self.device
        try:
            if d is not None:
                d.set_safety(self.safety)
                if d.info is not None and d.info.rig:
                    d.telemetry(True)
        except DeviceError as exc:
            self.note("error", f"setting the board up again after the reset failed: {exc}")

    def _add_samples(self, samples: list[P.Sample], now: float) -> None:
        if not samples:
            return
        cpn = self.counts_per_newton
        with self.state_lock:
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
        with self.state_lock:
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
        with self.state_lock:
            return [e for e in self._log if e["id"] > cursor]

    def samples_since(self, cursor: int) -> list[tuple[int, float, float, int]]:
        with self.state_lock:
            return [s for s in self._samples if s[0] > cursor]

    # ---- the view --------------------------------------------------------------------
    def snapshot(self, client: str | None = None) -> dict:
        """The state pages show (no secrets: the board's arming token never leaves the host)."""
        now = time.monotonic()
        with self.state_lock:
            st, info, arming = self.status, self.info, self._arming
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
                    "state": self.link, "port": self.url, "fed": self.fed(),
                    "heartbeat_age_s": None if self.last_contact is None else now - self.last_contact,
                    "page_heartbeat_age_s": None if c is None else now - c.heartbeat,
                    "silent_s": None if self.silent_since is None else now - self.silent_since,
                    "watchdog_ms": self._watchdog_ms,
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
                "mission": self.missions.snapshot(),
            }

    # ---- commands from pages ---------------------------------------------------------
    def command(self, client: str, msg: Any) -> dict:
        """Run one page message; returns ``{"ok": True, ...}`` or ``{"ok": False, "error": reason,
        "by": "host" | "board"}``. Never raises for bad input: the reason goes back to the page."""
        kind = msg.get("type") if isinstance(msg, dict) else None
        try:
            if not isinstance(msg, dict) or not isinstance(kind, str):
                raise Refused(f"a command must be a JSON object with a 'type', got {msg!r:.80}")
            if kind == "estop":  # every page may stop the robot
                return self.emergency_stop(client)
            if kind == "take_control":
                return self.take_control(client)
            if self.role(client) != "controller":
                raise Refused("this page is read-only: take control first")
            handler = {"set_stroke": self._cmd_set_stroke, "start": self._cmd_start, "stop": self._cmd_stop,
                       "arm": self._cmd_arm, "fire": self._cmd_fire, "clear_estop": self._cmd_clear_estop,
                       "release_control": self._cmd_release,
                       "mission_load": self.missions.load,
                       "mission_preview": lambda c, m: self.missions.start_preview(c),
                       "mission_run": lambda c, m: self.missions.run(c),
                       "mission_pause": lambda c, m: self.missions.pause(c),
                       "mission_resume": lambda c, m: self.missions.resume(c),
                       "mission_abort": self._cmd_mission_abort}.get(kind)
            if handler is None:
                raise Refused(f"unknown command {kind!r}")
            return handler(client, msg)
        except DeviceRejected as exc:
            reason = board_reason(exc)
            self.note("reply", f"board refused {exc.command}: {reason}", source=client, status=exc.status.name,
                       command=_safe(msg))
            return {"ok": False, "error": reason, "by": "board", "status": exc.status.name}
        except (Refused, ValueError) as exc:
            self.note("refused", f"{kind or 'command'} refused: {exc}", source=client, command=_safe(msg))
            return {"ok": False, "error": str(exc), "by": "host"}
        except DeviceError as exc:
            self.note("error", f"{kind} failed: {exc}", source=client)
            return {"ok": False, "error": f"device error: {exc}", "by": "link"}

    def _device(self) -> Device:
        if self.device is None:
            raise Refused(f"the board at {self.url} is not connected (link {self.link})")
        return self.device

    def _sent(self, client: str, text: str, **fields: Any) -> None:
        self.note("command", text, source=client, **fields)

    def _cmd_set_stroke(self, client: str, msg: dict) -> dict:
        layer = C.layer(msg.get("layer"))
        with self.state_lock:
            presets = dict(self.presets)
        req = C.stroke_request(msg, presets)
        return self.set_stroke(client, layer, req)

    def set_stroke(self, client: str, layer: int, req: C.StrokeRequest) -> dict:
        with self._io:
            d = self._device()
            self._sent(client, f"SET_STROKE layer {layer}: {_stroke_text(req)}", layer=layer, stroke=req.as_dict())
            d.set_stroke(layer, req.stroke, offset_deg=req.offset_deg, direction=req.direction)
        with self.state_lock:
            self.strokes[layer] = dict(req.as_dict(), on_board=True)
        self.note("reply", f"SET_STROKE layer {layer}: OK", source=client)
        return {"ok": True, "layer": layer, "stroke": req.as_dict()}

    def _cmd_start(self, client: str, msg: dict) -> dict:
        return self.start(client, C.layers(msg.get("layers")))

    def start(self, client: str, layers: tuple[int, ...]) -> dict:
        """Start ``layers`` (with those already running: the protocol's START takes a mask and is
        BUSY while running, so a running stroke is stopped and restarted with them, in phase)."""
        with self.state_lock:
            if self.estop:
                raise Refused("emergency stop is engaged: clear it first")
            missing = [k for k in layers if not ((stroke := self.strokes[k]) and stroke["on_board"])]
            if missing:
                raise Refused(f"layer {missing[0]} has no stroke on the board: set one first")
            running = set(self.status.running_layers) if self.status else set()
        mask = tuple(sorted(running | set(layers)))
        with self._io:
            d = self._device()
            if running:
                self._sent(client, f"STOP (to restart layers {list(mask)} together)")
                d.stop()
            self._sent(client, f"START layers {list(mask)}", layers=list(mask))
            d.start(mask)
            self._poll_status(uptime=False)
        self.note("reply", f"START layers {list(mask)}: OK", source=client)
        return {"ok": True, "running": list(mask)}

    def _cmd_stop(self, client: str, msg: dict) -> dict:
        layers = msg.get("layers")
        return self.stop(client, None if layers is None else C.layers(layers))

    def stop(self, client: str, layers: tuple[int, ...] | None = None) -> dict:
        """Stop ``layers`` (None: all). STOP stops every layer; the others are started again."""
        with self.state_lock:
            running = set(self.status.running_layers) if self.status else set()
        keep = tuple(sorted(running - set(layers))) if layers is not None else ()
        with self._io:
            d = self._device()
            self._sent(client, "STOP" + (f" (layers {list(layers)})" if layers else ""))
            d.stop()
            if keep and not self.estop:
                self._sent(client, f"START layers {list(keep)} (still running)")
                d.start(keep)
            self._poll_status(uptime=False)
        self.note("reply", "STOP: OK" + (f"; layers {list(keep)} restarted" if keep else ""), source=client)
        return {"ok": True, "running": list(keep)}

    def _cmd_arm(self, client: str, msg: dict) -> dict:
        return self.arm(client, C.layer(msg.get("layer")), C.slot(msg.get("slot")))

    def arm(self, client: str, layer: int, slot: int) -> dict:
        """ARM ``layer:slot``; returns the window and a one-time confirmation code that only this
        page receives and FIRE must carry (the board's token never leaves the host)."""
        with self.state_lock:
            if self.estop:
                raise Refused("emergency stop is engaged: clear it first")
            self._arming = None
        with self._io:
            d = self._device()
            self._sent(client, f"ARM {layer}:{slot}", layer=layer, slot=slot)
            at = time.monotonic()
            token, window_ms = d.arm(layer, slot)
        code = secrets.token_hex(8)
        with self.state_lock:
            self._arming = _Arming(layer, slot, token, window_ms / 1000.0, at, code, client)
        self.note("reply", f"ARM {layer}:{slot}: OK, FIRE within {window_ms} ms", source=client, window_ms=window_ms)
        return {"ok": True, "layer": layer, "slot": slot, "window_ms": window_ms, "confirm_code": code}

    def _cmd_fire(self, client: str, msg: dict) -> dict:
        layer, slot = C.layer(msg.get("layer")), C.slot(msg.get("slot"))
        code = msg.get("confirm_code")
        if not isinstance(code, str):
            raise Refused("FIRE needs the page's confirmation (the code its ARM returned)")
        return self.fire(client, layer, slot, code, C.pulse_ms(msg.get("pulse_ms")))

    def fire(self, client: str, layer: int, slot: int, code: str, pulse_ms: int | None = None) -> dict:
        """FIRE the slot this page armed, inside the board's window, with the code ARM gave it."""
        with self.state_lock:
            if self.estop:
                raise Refused("emergency stop is engaged: clear it first")
            a, self._arming = self._arming, None  # one FIRE per arming, right or wrong (as the board)
        if a is None or (a.layer, a.slot) != (layer, slot):
            raise Refused(f"not armed: ARM {layer}:{slot} first, then FIRE within the board's window")
        if a.client != client or not hmac.compare_digest(a.code, code):
            raise Refused("confirmation does not match this arming: ARM again")
        if time.monotonic() - a.at > a.window_s:
            raise Refused(f"not armed: the arming window of {a.window_s:g} s has passed; ARM again")
        with self._io:
            d = self._device()
            self._sent(client, f"FIRE {layer}:{slot}" + (f" pulse {pulse_ms} ms" if pulse_ms else ""),
                       layer=layer, slot=slot, pulse_ms=pulse_ms)
            used = d.fire(layer, slot, a.token, pulse_ms)
            self._poll_status(uptime=False)
        self.note("reply", f"FIRE {layer}:{slot}: OK, solenoid pulse {used} ms", source=client, pulse_ms=used)
        return {"ok": True, "layer": layer, "slot": slot, "pulse_ms": used}

    def detach(self, client: str, layer: int, slot: int, pulse_ms: int | None = None) -> dict:
        """ARM then FIRE at once, for a mission whose file the operator approved (never for a page)."""
        r = self.arm(client, layer, slot)
        return self.fire(client, layer, slot, r["confirm_code"], pulse_ms)

    def emergency_stop(self, client: str) -> dict:
        """Stop both layers (servos to neutral), drop any arming, and lock START/ARM/FIRE until the
        controlling page clears it. The protocol has no command that cuts a solenoid pulse under
        way: that ends by the board's timer within its pulse time (200 ms default, 500 ms at most)."""
        with self.state_lock:
            self.estop = True
            self._arming = None
        self.missions.abort("emergency stop")
        self.note("command", "EMERGENCY STOP: STOP both layers, arming dropped, START/ARM/FIRE locked", source=client)
        with self._io:
            d = self._device()
            d.stop()
            self._poll_status(uptime=False)
        with self.state_lock:
            sol = self.status is not None and self.status.solenoid_on
        self.note("reply", "EMERGENCY STOP: servos at neutral" + (
            "; a solenoid pulse under way ends by the board's timer" if sol else "; no solenoid on"), source=client)
        return {"ok": True, "solenoid_on": sol}

    def _cmd_mission_abort(self, client: str, msg: dict) -> dict:
        if not self.missions.abort(f"aborted by page {client}"):
            raise Refused("no mission is running")
        self.note("command", "mission abort: every layer stops", source=client)
        return {"ok": True}

    def _cmd_clear_estop(self, client: str, msg: dict) -> dict:
        with self.state_lock:
            self.estop = False
        self.note("info", "emergency stop cleared", source=client)
        return {"ok": True}

    def take_control(self, client: str) -> dict:
        with self.state_lock:
            if client not in self.clients:
                raise Refused("unknown page")
            old, self.controller = self.controller, client
            self.clients[client].heartbeat = time.monotonic()
            self._arming = None
        self.note("info", f"page {client} took control" + (f" from {old}" if old and old != client else ""),
                   source=client)
        return {"ok": True, "role": "controller"}

    def _cmd_release(self, client: str, msg: dict) -> dict:
        with self.state_lock:
            self.controller, self._arming = None, None
        self.note("info", f"page {client} released control", source=client)
        return {"ok": True, "role": "viewer"}


def _stroke_preset(values: Iterable[float]) -> tuple[float, float, float]:
    """A preset's (rise, fall, hold) [s] as the 3-tuple the presets hold."""
    rise, fall, hold = values
    return (rise, fall, hold)


def _flags(st: P.BoardStatus) -> tuple:
    return (st.running, st.armed, st.solenoid_on, st.watchdog_tripped, st.cooling, st.running_layers, st.detached)


def _stroke_text(req: C.StrokeRequest) -> str:
    s = req.stroke
    pre = f"controller {req.preset}: " if req.preset else ""
    return (f"{pre}rise {s.rise:g} s, fall {s.fall:g} s, hold {s.hold:g} s, amplitude "
            f"{math.degrees(s.amplitude):g} deg, {s.shape}")


def _safe(msg: Any) -> Any:
    """A page message for the record, without its confirmation code."""
    if isinstance(msg, dict):
        return {k: ("***" if k == "confirm_code" else v) for k, v in msg.items()}
    return repr(msg)[:200]


def _layout(robot: str) -> list[list[float]]:
    """Slot angles [deg] of each layer of ``robot`` (file or preset), for the top view."""
    from featherstar.robot.description import load_robot

    r = load_robot(robot)
    out = [[round(math.degrees(s.angle), 3) for s in layer.slots] for layer in r.layers]
    if len(out) != P.N_LAYERS or any(len(a) != P.N_SLOTS for a in out):
        raise ValueError(f"robot {robot!r} has {[len(a) for a in out]} slots per layer; the board drives "
                         f"{P.N_LAYERS} layers of {P.N_SLOTS}")
    return out
