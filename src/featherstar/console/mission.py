"""Missions: the events file of ``featherstar swim --events`` run on the board, timed by the host.

A mission sets the stroke on both layers, starts the layers that flap from t = 0, then at each
event's time sheds a feather (ARM + FIRE: the operator approved the file, as ``device detach``) or
switches a layer on / off, keeping the link fed all the while (the console session polls the
board), and stops every layer at the end, on an error or on Ctrl-C. Everything goes to the session
file; :func:`events_from_record` reads the executed events back from it.

The protocol's START takes a mask and STOP stops every layer, so switching one layer on or off
while the other runs restarts the other's stroke from its start (both stay in phase).
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from featherstar.console import commands as C
from featherstar.console.refusals import Refused, board_reason
from featherstar.device.errors import DeviceError, DeviceRejected
from featherstar.device.limits import N_LAYERS, N_SLOTS

if TYPE_CHECKING:  # the swim package is imported where an event is made, not for --help
    from featherstar.swim.events import Event

log = logging.getLogger(__name__)

MISSION = "mission"


class MissionAborted(Exception):
    """A running mission was aborted (from the page, an emergency stop, the page leaving)."""


@dataclasses.dataclass(frozen=True)
class Mission:
    """A checked plan: the events in order (``featherstar.swim.events.Event``, as a swim takes them),
    the stroke, the layers on at t = 0 and the duration [s]."""

    events: tuple[Event, ...]
    stroke: C.StrokeRequest
    layers_on: tuple[int, ...]
    duration: float


def check_events(events, duration: float, layers_on: tuple[int, ...] = (1, 2),
                 detached: tuple[tuple[int, int], ...] = ()) -> tuple[Event, ...]:
    """Check a mission's events as given (not sorted): times increasing and inside (0, duration),
    layers and slots on the board, no slot shed twice (nor one the board reports detached).
    ValueError naming the event otherwise."""
    from featherstar.swim.events import Event

    out = []
    shed = set(detached)
    last = 0.0
    for i, e in enumerate(events):
        where = f"event {i + 1} ({e.kind} at {e.time:g} s)"
        if not 0.0 < e.time < duration:
            raise ValueError(f"{where}: time must be inside the mission (0, {duration:g}) s")
        if e.time < last:
            raise ValueError(f"{where}: events are out of order (it comes after one at {last:g} s); "
                             "list them by time")
        last = e.time
        if not 1 <= e.layer <= N_LAYERS:
            raise ValueError(f"{where}: layer must be 1..{N_LAYERS}, got {e.layer}")
        if e.kind == "detach":
            if not 1 <= e.slot <= N_SLOTS:
                raise ValueError(f"{where}: slot must be 1..{N_SLOTS}, got {e.slot}")
            if (e.layer, e.slot) in shed:
                raise ValueError(f"{where}: slot {e.layer}:{e.slot} is already detached"
                                 + (" (by the board)" if (e.layer, e.slot) in detached else " earlier in the mission"))
            shed.add((e.layer, e.slot))
        out.append(Event(float(e.time), e.kind, int(e.layer), int(e.slot)))
    for k in layers_on:
        C.layer(k)
    return tuple(out)


def load_mission(path: str | Path, stroke: C.StrokeRequest, duration: float | None = None,
                 layers_on: tuple[int, ...] = (1, 2)) -> Mission:
    """Read ``path`` with the swim command's reader and check it; ``duration`` defaults to the
    last event's time + 2 s."""
    from featherstar.swim.events import load_events

    events = load_events(path)
    if duration is None:
        duration = (max((e.time for e in events), default=0.0)) + 2.0
    duration = C.number("mission duration", duration, 0.001, 24 * 3600.0, "s")
    return Mission(check_events(events, duration, layers_on), stroke, tuple(sorted(set(layers_on))), duration)


def run_mission(session, mission: Mission, *, on_event: Callable[[dict], None] | None = None,
                clock: Callable[[], float] = time.monotonic, control=None) -> dict:
    """Run ``mission`` on an open ConsoleSession; returns what was executed.

    The result's ``events`` list each executed event: ``time_s`` (planned), ``executed_s`` (host
    time since the start when the command was sent), ``kind``, ``layer``, ``slot``, ``reply``
    (``OK`` or the reason it was refused) and ``ok``. The layers are stopped at the end and on an
    abort; on KeyboardInterrupt and on an error the board gets an emergency stop instead (ESTOP:
    a detach pulse under way is cut too, and the board stays latched until CLEAR). ``stopped``
    says which: end / interrupted / error / aborted. ``control`` (a
    :class:`featherstar.console.mission_run.MissionControl`) pauses and aborts it between events;
    its clock, which stands still while paused, times the events."""
    with session.state_lock:
        st = session.status
    session.wait_presets()
    check_events(mission.events, mission.duration, mission.layers_on, st.detached if st else ())
    rec = session.recorder
    executed: list[dict] = []
    stopped = "end"
    abort_reason = None
    if control is not None:
        clock = control.clock
    session.hold(MISSION, True)
    try:
        for layer in (1, 2):
            _ok(session.set_stroke(MISSION, layer, mission.stroke))
        if rec is not None:
            rec.write("mission", phase="start", duration_s=mission.duration, layers_on=list(mission.layers_on),
                      stroke=mission.stroke.as_dict(), planned=[dataclasses.asdict(e) for e in mission.events])
        if mission.layers_on:
            _ok(session.start(MISSION, mission.layers_on))
        t0 = clock()
        if control is not None:
            control.t0 = t0
        for e in mission.events:
            _wait_until(t0 + e.time, clock, session, control)
            at = clock() - t0
            try:
                if e.kind == "detach":
                    r = session.detach(MISSION, e.layer, e.slot)
                elif e.kind == "layer_on":
                    r = session.start(MISSION, (e.layer,))
                else:
                    r = session.stop(MISSION, (e.layer,))
            except DeviceRejected as exc:  # the board said no (busy, detached): noted, the mission goes on
                r = {"ok": False, "error": board_reason(exc)}
            except Refused as exc:  # the host said no (e.g. the board reset and lost its strokes)
                r = {"ok": False, "error": str(exc)}
            row = {"time_s": e.time, "executed_s": round(at, 4), "kind": e.kind, "layer": e.layer, "slot": e.slot,
                   "ok": bool(r.get("ok")), "reply": "OK" if r.get("ok") else r.get("error", "?")}
            executed.append(row)
            if rec is not None:
                rec.write("mission", phase="event", event=row)
            if on_event:
                on_event(row)
        _wait_until(t0 + mission.duration, clock, session, control)
    except KeyboardInterrupt:
        stopped = "interrupted"
    except MissionAborted as exc:
        stopped, abort_reason = "aborted", str(exc)
    except Exception:
        stopped = "error"
        raise
    finally:
        try:
            if stopped in ("interrupted", "error"):
                # Ctrl-C or a failure mid-mission: ESTOP, which also cuts a detach pulse under way;
                # the board stays latched until `featherstar device clear` (or the console's Clear).
                # A link that is down must not hide why the mission ended (the error, or Ctrl-C).
                try:
                    session.emergency_stop(MISSION)
                except (DeviceError, Refused) as exc:
                    log.error("mission %s: the emergency stop could not be sent: %s", stopped, exc)
                    if rec is not None:
                        rec.write("mission", phase="estop_failed", reason=str(exc))
            else:
                session.stop(MISSION)
        finally:
            session.hold(MISSION, False)
            if rec is not None:
                rec.write("mission", phase="end", stopped=stopped, executed=len(executed),
                          **({"reason": abort_reason} if abort_reason else {}))
    with session.state_lock:
        st = session.status
    return {"duration_s": mission.duration, "stopped": stopped, "abort_reason": abort_reason,
            "stroke": mission.stroke.as_dict(),
            "layers_on": list(mission.layers_on), "events": executed,
            "detached": [f"{a}:{b}" for a, b in st.detached] if st else []}


def _ok(result: dict) -> None:
    if not result.get("ok"):
        raise DeviceError(f"mission set-up refused: {result.get('error')}")


def _wait_until(t: float, clock: Callable[[], float], session=None, control=None) -> None:
    while True:
        if control is not None:
            control.checkpoint(session)  # a pause holds here; an abort raises MissionAborted
        left = t - clock()
        if left <= 0:
            return
        delay = min(left, 0.005) if left < 0.02 else min(left - 0.01, 0.1)
        if control is not None:
            control.sleep(delay)
        else:
            time.sleep(delay)


def events_from_record(path: str | Path) -> list[dict]:
    """The executed events of the mission in a session file, as :func:`run_mission` returned them."""
    from featherstar.console.recorder import read_session

    return [r["event"] for r in read_session(path) if r["kind"] == "mission" and r.get("phase") == "event"]


def predict(mission: Mission, robot: str = "paper", attached: str | None = None, feathers: str = "tables") -> dict:
    """``featherstar swim`` of the mission (free swimming, the mission's stroke on every layer):
    the predicted path, sampled every 0.5 s, and the swim summary. ``feathers``: the feather model
    (``flexible``: every feather a chain riding the body, driven through the servo model as the
    robot's are, so that layer switches take the firmware's path)."""
    from featherstar.robot.configuration import Configuration
    from featherstar.robot.description import load_robot
    from featherstar.swim.events import Event
    from featherstar.swim.simulate import SwimOptions, summary, swim

    r = load_robot(robot)
    r = dataclasses.replace(r, layers=tuple(dataclasses.replace(layer, stroke=mission.stroke.stroke)
                                            for layer in r.layers))
    config = Configuration.parse(r, attached) if attached else Configuration.full(r)
    events = [Event(e.time, e.kind, e.layer, e.slot) for e in mission.events]
    ds = swim(config, SwimOptions(duration=mission.duration, layers_on=mission.layers_on, feathers=feathers,
                                  servo=feathers == "flexible"), events)
    t = ds["time"].values
    step = max(1, round(0.5 / float(t[1] - t[0]))) if len(t) > 1 else 1
    path = [[float(t), *(float(v) for v in p)] for t, p in
            zip(ds["time"].values[::step], ds["position"].values[::step])]
    return {"summary": summary(ds), "path_t_xyz_m": path}
