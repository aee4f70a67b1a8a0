"""Missions from the console page: load (the events TOML as text), preview (the ``--dry-run``
predicted path), run, pause / resume, abort.

:class:`MissionControl` is what a running :func:`featherstar.console.mission.run_mission` checks
between events: a pause stops every layer (servos to neutral) and stops the mission's clock, so
the events still come at their mission times after a resume, which starts the layers that were
running again (from stroke time 0); an abort stops every layer and ends the mission
(``stopped: "aborted"``). :class:`ConsoleMissions` holds the page's mission and its thread; the
session's emergency stop, and the controlling page leaving, abort it.
"""

from __future__ import annotations

import logging
import tempfile
import threading
import time
from pathlib import Path
from typing import Any, Callable

from featherstar.console import commands as C
from featherstar.console.mission import (MISSION, Mission, MissionAborted, check_events, load_mission, predict,
                                         run_mission)
from featherstar.console.refusals import Refused

log = logging.getLogger(__name__)

#: The largest events file a page may send [characters] (a mission has a few dozen events).
MAX_TOML_CHARS = 65536


class MissionControl:
    """Pause / resume / abort of one running mission, and its clock [s], which stands still while
    paused. The page's thread requests; the mission's thread acts in :meth:`checkpoint`."""

    def __init__(self, clock: Callable[[], float] = time.monotonic):
        self._base = clock
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._pause = False
        self._abort: str | None = None
        self.paused = False
        self._paused_at = 0.0
        self._paused_total = 0.0
        self.paused_layers: tuple[int, ...] = ()
        #: the mission clock's value at the mission's start (set by run_mission)
        self.t0: float | None = None

    def clock(self) -> float:
        with self._lock:
            now = self._paused_at if self.paused else self._base()
            return now - self._paused_total

    def elapsed(self) -> float | None:
        """Mission time since the start [s] (pauses left out), None before it starts."""
        return None if self.t0 is None else self.clock() - self.t0

    def pause(self) -> None:
        with self._lock:
            self._pause = True
        self._wake.set()

    def resume(self) -> None:
        with self._lock:
            self._pause = False
        self._wake.set()

    def abort(self, reason: str) -> None:
        with self._lock:
            if self._abort is None:
                self._abort = reason
        self._wake.set()

    @property
    def pause_requested(self) -> bool:
        return self._pause

    def sleep(self, seconds: float) -> None:
        """Sleep up to ``seconds``, woken early by a pause, resume or abort."""
        self._wake.wait(seconds)
        self._wake.clear()

    def checkpoint(self, session) -> None:
        """In the mission's thread: raise MissionAborted after an abort; on a pause request stop
        every layer, hold until resumed (or aborted), then start the layers that ran again."""
        if self._abort is not None:
            raise MissionAborted(self._abort)
        if not self._pause:
            return
        with session.state_lock:
            running = tuple(session.status.running_layers) if session.status else ()
        session.stop(MISSION)
        with self._lock:
            self._paused_at = self._base()
            self.paused, self.paused_layers = True, running
        if session.recorder is not None:
            session.recorder.write("mission", phase="pause", mission_s=self.clock(), layers_running=list(running))
        session.note("info", f"mission paused at {self.clock():.2f} s: every layer stopped", source=MISSION)
        while self._pause and self._abort is None:
            self.sleep(0.1)
        if self._abort is not None:
            raise MissionAborted(self._abort)
        if running:
            session.start(MISSION, running)
        with self._lock:
            self._paused_total += self._base() - self._paused_at
            self.paused = False
        if session.recorder is not None:
            session.recorder.write("mission", phase="resume", mission_s=self.clock(), layers_running=list(running))
        session.note("info", f"mission resumed at {self.clock():.2f} s" +
                      (f": layers {list(running)} started again" if running else ""), source=MISSION)


class ConsoleMissions:
    """The mission of a console session: ``state`` is ``none``, ``loaded``, ``running``,
    ``paused``, ``done`` (ended: see ``result['stopped']``) or ``error``; the preview is
    ``idle`` / ``running`` / ``done`` / ``error``."""

    def __init__(self, session):
        self.session = session
        self._lock = threading.RLock()
        self.mission: Mission | None = None
        self.name: str | None = None
        self.state = "none"
        self.error: str | None = None
        self.preview_state = "idle"
        self.preview: dict | None = None
        self.preview_error: str | None = None
        self.executed: list[dict] = []
        self.result: dict | None = None
        self.control: MissionControl | None = None
        self.started_by: str | None = None
        self._thread: threading.Thread | None = None
        self._generation = 0

    # ---- page commands (the session checked that the page controls) -----------------------
    def load(self, client: str, msg: dict) -> dict:
        text, name = msg.get("toml"), msg.get("name", "mission.toml")
        if not isinstance(text, str):
            raise ValueError(f"mission toml must be the events file's text, got {text!r:.60}")
        if len(text) > MAX_TOML_CHARS:
            raise ValueError(f"mission file is {len(text)} characters; at most {MAX_TOML_CHARS} are taken")
        if not isinstance(name, str) or not name.strip():
            raise ValueError(f"mission name must be a file name, got {name!r:.60}")
        name = Path(name).name or "mission.toml"
        with self.session.state_lock:
            presets = dict(self.session.presets)
            st = self.session.status
        stroke = C.stroke_request(_dict("mission stroke", msg.get("stroke", {"preset": 1})), presets)
        lo = msg.get("layers_on", [1, 2])
        layers_on = () if lo == [] else C.layers(lo)
        duration = msg.get("duration_s")
        if duration is not None:
            duration = C.number("mission duration", duration, 0.001, 24 * 3600.0, "s")
        with self._lock:
            if self.state in ("running", "paused"):
                raise Refused("a mission is running: abort it before loading another")
        with tempfile.TemporaryDirectory(prefix="featherstar-mission-") as d:
            path = Path(d) / name
            path.write_text(text, encoding="utf-8")
            mission = load_mission(path, stroke, duration, layers_on)
        check_events(mission.events, mission.duration, mission.layers_on, st.detached if st else ())
        with self._lock:
            self._generation += 1
            self.mission, self.name, self.state, self.error = mission, name, "loaded", None
            self.preview_state, self.preview, self.preview_error = "idle", None, None
            self.executed, self.result = [], None
        self.session.note("info", f"mission {name} loaded: {len(mission.events)} events over "
                                   f"{mission.duration:g} s, layers {list(mission.layers_on)} from t = 0",
                           source=client)
        return {"ok": True, "mission": self.snapshot()}

    def start_preview(self, client: str, feathers: str = "tables") -> dict:
        """``featherstar swim`` of the loaded mission, in the background (seconds): ``feathers``
        ``tables`` (fast) or ``flexible`` (the coupled model, about 2 s per 25 s of mission)."""
        if feathers not in ("tables", "flexible"):
            raise Refused(f"the preview's feathers must be 'tables' or 'flexible', got {feathers!r:.40}")
        with self._lock:
            mission, gen = self._loaded(), self._generation
            if self.preview_state == "running":
                raise Refused("the preview is already being computed")
            self.preview_state, self.preview_error = "running", None

        def work() -> None:
            try:
                pred = predict(mission, self.session.robot, feathers=feathers)
            except Exception as exc:  # noqa: BLE001 - the page shows why the simulation failed
                log.warning("mission preview failed: %s", exc)
                with self._lock:
                    if gen == self._generation:
                        self.preview_state, self.preview_error = "error", str(exc)
                return
            with self._lock:
                if gen == self._generation:
                    self.preview_state, self.preview = "done", pred

        threading.Thread(target=work, name="console-mission-preview", daemon=True).start()
        self.session.note("info", f"mission {self.name}: computing the predicted path (featherstar swim)",
                           source=client)
        return {"ok": True, "preview": "running"}

    def run(self, client: str) -> dict:
        with self._lock:
            mission = self._loaded()
            if self.state in ("running", "paused"):
                raise Refused("the mission is already running")
            with self.session.state_lock:
                if self.session.estop:
                    raise Refused("emergency stop is engaged: clear it first")
            if self.session.device is None:
                raise Refused(f"the board at {self.session.url} is not connected")
            self.control = control = MissionControl()
            self.state, self.error, self.executed, self.result = "running", None, [], None
            self.started_by = client
            gen = self._generation

        def on_event(row: dict) -> None:
            with self._lock:
                self.executed.append(row)

        def work() -> None:
            try:
                result = run_mission(self.session, mission, on_event=on_event, control=control)
            except Exception as exc:  # noqa: BLE001 - the layers were stopped; the page shows why
                log.warning("mission failed: %s", exc)
                self.session.note("error", f"mission {self.name} failed: {exc}", source=MISSION)
                with self._lock:
                    if gen == self._generation:
                        self.state, self.error = "error", str(exc)
                return
            with self._lock:
                self.result, self.state = result, "done"
            self.session.note("info", f"mission {self.name} ended ({result['stopped']}"
                               + (f": {result['abort_reason']}" if result.get("abort_reason") else "")
                               + f"); {len(result['events'])} events executed", source=MISSION)

        self._thread = threading.Thread(target=work, name="console-mission", daemon=True)
        self._thread.start()
        return {"ok": True, "state": "running"}

    def pause(self, client: str) -> dict:
        control = self._running()
        control.pause()
        self.session.note("command", "mission pause requested", source=client)
        return {"ok": True}

    def resume(self, client: str) -> dict:
        control = self._running()
        if not control.pause_requested:
            raise Refused("the mission is not paused")
        control.resume()
        self.session.note("command", "mission resume requested", source=client)
        return {"ok": True}

    def abort(self, reason: str) -> bool:
        """Abort a running mission (every layer is stopped by its thread); False if none runs."""
        with self._lock:
            control = self.control if self.state in ("running", "paused") else None
        if control is None:
            return False
        control.abort(reason)
        return True

    def join(self, timeout: float = 5.0) -> None:
        t = self._thread
        if t is not None:
            t.join(timeout)

    # ---- the view ---------------------------------------------------------------------------
    def snapshot(self) -> dict[str, Any]:
        with self._lock:
            m, control = self.mission, self.control
            state = self.state
            if state == "running" and control is not None and control.paused:
                state = "paused"
            running = state in ("running", "paused")
            return {
                "state": state, "name": self.name, "error": self.error,
                "duration_s": m.duration if m else None,
                "layers_on": list(m.layers_on) if m else None,
                "stroke": m.stroke.as_dict() if m else None,
                "planned": [{"time_s": e.time, "kind": e.kind, "layer": e.layer, "slot": e.slot}
                            for e in m.events] if m else [],
                "executed": list(self.executed),
                "elapsed_s": control.elapsed() if running and control is not None else None,
                "stopped": self.result["stopped"] if self.result else None,
                "abort_reason": self.result.get("abort_reason") if self.result else None,
                "preview": {"state": self.preview_state, "error": self.preview_error,
                            "path_t_xyz_m": self.preview["path_t_xyz_m"] if self.preview else None,
                            "summary": self.preview["summary"] if self.preview else None},
            }

    # ---- helpers ----------------------------------------------------------------------------
    def _loaded(self) -> Mission:
        if self.mission is None:
            raise Refused("no mission loaded: load an events file first")
        return self.mission

    def _running(self) -> MissionControl:
        with self._lock:
            if self.state not in ("running", "paused") or self.control is None:
                raise Refused("no mission is running")
            return self.control


def _dict(name: str, value: Any) -> dict:
    if not isinstance(value, dict):
        raise ValueError(f"{name} must be an object (preset or rise_s/fall_s/hold_s), got {value!r:.60}")
    return value

