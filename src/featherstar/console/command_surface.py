"""What pages (and missions) may do to a console session: page control, commands, presets.

:class:`CommandSurface` runs every command through the same driver calls as the CLI
(``featherstar.device.Device``), holding the link's ``io`` lock, after the checks in
``featherstar.console.commands``; it notes each command and its reply in the session's log and
keeps the state pages read (strokes, arming, emergency stop, who controls) in the
:class:`~featherstar.console.telemetry.Telemetry`. :meth:`CommandSurface.command` takes one page
message and never raises for bad input: a refusal by the host (:class:`Refused`, ``ValueError``),
by the board (``DeviceRejected``) or a link failure comes back as the reason, for the page.

One page controls the session (the first to connect, or the last to take control); the others are
read-only, except that any page may press the emergency stop. Presets are the controllers'
``(rise, fall, hold)`` [s]: 1 and 2 as the source gives them, 3 computed in the background.
"""

from __future__ import annotations

import hmac
import logging
import math
import secrets
import threading
import time
from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

from featherstar.console import commands as C
from featherstar.console.link_loop import LinkLoop
from featherstar.console.refusals import Refused, board_reason
from featherstar.console.telemetry import Arming, Client, Telemetry
from featherstar.device.driver import Device
from featherstar.device.errors import DeviceError, DeviceRejected

if TYPE_CHECKING:
    from featherstar.console.mission_run import ConsoleMissions

log = logging.getLogger("featherstar.console.session")  # the session's log, as before the split

#: Longest wait of a mission for the background presets [s] (a few feather simulations; a cold
#: kernel cache compiles first, about 30 s).
PRESETS_WAIT_S = 60.0


class CommandSurface:
    """The commands of a session: pages connecting and leaving, page messages, and the calls a
    mission makes (``set_stroke``, ``start``, ``stop``, ``detach``)."""

    def __init__(self, telemetry: Telemetry, link_loop: LinkLoop, missions: ConsoleMissions):
        self.telemetry = telemetry
        self.link_loop = link_loop
        self.missions = missions
        self._presets_thread: threading.Thread | None = None

    # ---- presets ---------------------------------------------------------------------
    def source_presets(self) -> None:
        """Controllers 1 and 2 of the source, as the report runs them."""
        from featherstar.swim.experiments import CONTROLLERS

        self.telemetry.presets[1] = _stroke_preset(CONTROLLERS["controller 1"])
        self.telemetry.presets[2] = _stroke_preset(CONTROLLERS["controller 2"])

    def load_presets_in_background(self) -> None:
        """Compute controller 3's preset in its own thread (:meth:`wait_presets` waits for it)."""
        self._presets_thread = threading.Thread(target=self._load_presets, name="console-presets", daemon=True)
        self._presets_thread.start()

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
        t = self.telemetry
        try:
            from featherstar.swim.experiments import controller3

            c3 = _stroke_preset(float(v) for v in controller3(False))
            with t.lock:
                t.presets[3] = c3
        except Exception as exc:  # noqa: BLE001 - the console still runs with custom strokes; the page says why
            log.warning("controller presets unavailable: %s", exc)
            with t.lock:
                t.preset_error = f"controller presets unavailable: {exc}"

    # ---- pages -----------------------------------------------------------------------
    def connect(self, client: str) -> str:
        """A page opened; it controls the session if nobody does. Returns its role."""
        t = self.telemetry
        now = time.monotonic()
        with t.lock:
            t.clients[client] = Client(client, now, now)
            if t.controller is None:
                t.controller = client
        role = t.role(client)
        t.note("info", f"page {client} connected ({role})", source=client)
        return role

    def disconnect(self, client: str) -> None:
        """A page closed. If it controlled the session, its heartbeats stop with it."""
        t = self.telemetry
        with t.lock:
            t.clients.pop(client, None)
            was = t.controller == client
            if was:
                t.controller = None
                t.arming = None
        if was and self.missions.abort(f"the controlling page {client} left"):
            t.note("link", f"controlling page {client} left: its mission is aborted (every layer stopped)",
                   source=client)
        if was:
            t.note("link", f"controlling page {client} left: the host stops feeding the board, whose "
                           f"watchdog stops a running stroke within {self.link_loop.watchdog_ms} ms", source=client)
        else:
            t.note("info", f"page {client} left", source=client)

    def page_heartbeat(self, client: str) -> None:
        t = self.telemetry
        with t.lock:
            c = t.clients.get(client)
            if c is not None:
                c.heartbeat = time.monotonic()

    def hold(self, holder: str, on: bool) -> None:
        """A program (a mission) keeps the link fed without a page while ``on``."""
        t = self.telemetry
        with t.lock:
            (t.holders.add if on else t.holders.discard)(holder)

    # ---- commands from pages ---------------------------------------------------------
    def command(self, client: str, msg: Any) -> dict:
        """Run one page message; returns ``{"ok": True, ...}`` or ``{"ok": False, "error": reason,
        "by": "host" | "board"}``. Never raises for bad input: the reason goes back to the page."""
        note = self.telemetry.note
        kind = msg.get("type") if isinstance(msg, dict) else None
        try:
            if not isinstance(msg, dict) or not isinstance(kind, str):
                raise Refused(f"a command must be a JSON object with a 'type', got {msg!r:.80}")
            if kind == "estop":  # every page may stop the robot
                return self.emergency_stop(client)
            if kind == "take_control":
                return self.take_control(client)
            if self.telemetry.role(client) != "controller":
                raise Refused("this page is read-only: take control first")
            handler = {"set_stroke": self._cmd_set_stroke, "start": self._cmd_start, "stop": self._cmd_stop,
                       "arm": self._cmd_arm, "fire": self._cmd_fire, "clear_estop": self._cmd_clear_estop,
                       "refit": self._cmd_refit,
                       "release_control": self._cmd_release,
                       "mission_load": self.missions.load,
                       "mission_preview": lambda c, m: self.missions.start_preview(c, m.get("feathers", "tables")),
                       "mission_run": lambda c, m: self.missions.run(c),
                       "mission_pause": lambda c, m: self.missions.pause(c),
                       "mission_resume": lambda c, m: self.missions.resume(c),
                       "mission_abort": self._cmd_mission_abort}.get(kind)
            if handler is None:
                raise Refused(f"unknown command {kind!r}")
            return handler(client, msg)
        except DeviceRejected as exc:
            reason = board_reason(exc)
            note("reply", f"board refused {exc.command}: {reason}", source=client, status=exc.status.name,
                 command=_safe(msg))
            return {"ok": False, "error": reason, "by": "board", "status": exc.status.name}
        except (Refused, ValueError) as exc:
            note("refused", f"{kind or 'command'} refused: {exc}", source=client, command=_safe(msg))
            return {"ok": False, "error": str(exc), "by": "host"}
        except DeviceError as exc:
            note("error", f"{kind} failed: {exc}", source=client)
            return {"ok": False, "error": f"device error: {exc}", "by": "link"}

    def _device(self) -> Device:
        d = self.link_loop.device
        if d is None:
            raise Refused(f"the board at {self.link_loop.url} is not connected (link {self.telemetry.link})")
        return d

    def _sent(self, client: str, text: str, **fields: Any) -> None:
        self.telemetry.note("command", text, source=client, **fields)

    def _cmd_set_stroke(self, client: str, msg: dict) -> dict:
        t = self.telemetry
        layer = C.layer(msg.get("layer"))
        with t.lock:
            presets = dict(t.presets)
        req = C.stroke_request(msg, presets)
        return self.set_stroke(client, layer, req)

    def set_stroke(self, client: str, layer: int, req: C.StrokeRequest) -> dict:
        t = self.telemetry
        with self.link_loop.io:
            d = self._device()
            self._sent(client, f"SET_STROKE layer {layer}: {_stroke_text(req)}", layer=layer, stroke=req.as_dict())
            d.set_stroke(layer, req.stroke, offset_deg=req.offset_deg, direction=req.direction)
        with t.lock:
            t.strokes[layer] = dict(req.as_dict(), on_board=True)
        t.note("reply", f"SET_STROKE layer {layer}: OK", source=client)
        return {"ok": True, "layer": layer, "stroke": req.as_dict()}

    def _cmd_start(self, client: str, msg: dict) -> dict:
        return self.start(client, C.layers(msg.get("layers")))

    def start(self, client: str, layers: tuple[int, ...]) -> dict:
        """Start ``layers``. With other layers running, the board lets them join at the running
        stroke time (START, protocol 1.1), so the running ones go on undisturbed, in phase."""
        t = self.telemetry
        with t.lock:
            if t.estop:
                raise Refused("emergency stop is engaged: clear it first")
            missing = [k for k in layers if not ((stroke := t.strokes[k]) and stroke["on_board"])]
            if missing:
                raise Refused(f"layer {missing[0]} has no stroke on the board: set one first")
            running = set(t.status.running_layers) if t.status else set()
        new = tuple(sorted(set(layers) - running))
        mask = tuple(sorted(running | set(layers)))
        with self.link_loop.io:
            self._not_latched()  # again: an emergency stop may have come while this waited for the link
            d = self._device()
            if new:
                self._sent(client, f"START layers {list(new)}" + (f" (joining {sorted(running)})" if running else ""),
                           layers=list(new))
                d.start(new)
            self.link_loop.poll_status(uptime=False)
        t.note("reply", f"START layers {list(new)}: OK" if new else f"layers {list(layers)} run already",
               source=client)
        return {"ok": True, "running": list(mask)}

    def _cmd_stop(self, client: str, msg: dict) -> dict:
        layers = msg.get("layers")
        return self.stop(client, None if layers is None else C.layers(layers))

    def stop(self, client: str, layers: tuple[int, ...] | None = None) -> dict:
        """Stop ``layers`` (None: all, STOP); single layers with STOP_LAYERS, the others run on."""
        t = self.telemetry
        with t.lock:
            running = set(t.status.running_layers) if t.status else set()
        keep = tuple(sorted(running - set(layers))) if layers is not None else ()
        with self.link_loop.io:
            d = self._device()
            self._sent(client, "STOP" + (f" (layers {list(layers)})" if layers else ""))
            d.stop(layers)
            self.link_loop.poll_status(uptime=False)
        t.note("reply", "STOP: OK" + (f"; layers {list(keep)} run on" if keep else ""), source=client)
        return {"ok": True, "running": list(keep)}

    def _cmd_arm(self, client: str, msg: dict) -> dict:
        return self.arm(client, C.layer(msg.get("layer")), C.slot(msg.get("slot")))

    def arm(self, client: str, layer: int, slot: int) -> dict:
        """ARM ``layer:slot``; returns the window and a one-time confirmation code that only this
        page receives and FIRE must carry (the board's token never leaves the host)."""
        t = self.telemetry
        with t.lock:
            if t.estop:
                raise Refused("emergency stop is engaged: clear it first")
            t.arming = None
        with self.link_loop.io:
            self._not_latched()
            d = self._device()
            self._sent(client, f"ARM {layer}:{slot}", layer=layer, slot=slot)
            at = time.monotonic()
            token, window_ms = d.arm(layer, slot)
        code = secrets.token_hex(8)
        with t.lock:
            t.arming = Arming(layer, slot, token, window_ms / 1000.0, at, code, client)
        t.note("reply", f"ARM {layer}:{slot}: OK, FIRE within {window_ms} ms", source=client, window_ms=window_ms)
        return {"ok": True, "layer": layer, "slot": slot, "window_ms": window_ms, "confirm_code": code}

    def _cmd_fire(self, client: str, msg: dict) -> dict:
        layer, slot = C.layer(msg.get("layer")), C.slot(msg.get("slot"))
        code = msg.get("confirm_code")
        if not isinstance(code, str):
            raise Refused("FIRE needs the page's confirmation (the code its ARM returned)")
        return self.fire(client, layer, slot, code, C.pulse_ms(msg.get("pulse_ms")))

    def fire(self, client: str, layer: int, slot: int, code: str, pulse_ms: int | None = None) -> dict:
        """FIRE the slot this page armed, inside the board's window, with the code ARM gave it."""
        t = self.telemetry
        with t.lock:
            if t.estop:
                raise Refused("emergency stop is engaged: clear it first")
            a, t.arming = t.arming, None  # one FIRE per arming, right or wrong (as the board)
        if a is None or (a.layer, a.slot) != (layer, slot):
            raise Refused(f"not armed: ARM {layer}:{slot} first, then FIRE within the board's window")
        if a.client != client or not hmac.compare_digest(a.code, code):
            raise Refused("confirmation does not match this arming: ARM again")
        if time.monotonic() - a.at > a.window_s:
            raise Refused(f"not armed: the arming window of {a.window_s:g} s has passed; ARM again")
        with self.link_loop.io:
            self._not_latched()
            d = self._device()
            self._sent(client, f"FIRE {layer}:{slot}" + (f" pulse {pulse_ms} ms" if pulse_ms else ""),
                       layer=layer, slot=slot, pulse_ms=pulse_ms)
            used = d.fire(layer, slot, a.token, pulse_ms)
            self.link_loop.poll_status(uptime=False)
        t.note("reply", f"FIRE {layer}:{slot}: OK, solenoid pulse {used} ms", source=client, pulse_ms=used)
        return {"ok": True, "layer": layer, "slot": slot, "pulse_ms": used}

    def _cmd_refit(self, client: str, msg: dict) -> dict:
        return self.refit(client, C.layer(msg.get("layer")), C.slot(msg.get("slot")))

    def refit(self, client: str, layer: int, slot: int) -> dict:
        """Tell the board a feather was put back on ``layer``:``slot`` (REFIT: its detached state is
        cleared, so it can be armed and fired again), as ``featherstar device refit`` does."""
        with self.link_loop.io:
            d = self._device()
            self._sent(client, f"REFIT {layer}:{slot}", layer=layer, slot=slot)
            left = d.refit([(layer, slot)])
            self.link_loop.poll_status(uptime=False)
        names = [f"{a}:{b}" for a, b in left]
        self.telemetry.note("reply", f"REFIT {layer}:{slot}: OK; detached now: {', '.join(names) or 'none'}",
                            source=client)
        return {"ok": True, "layer": layer, "slot": slot, "detached": [list(x) for x in left]}

    def detach(self, client: str, layer: int, slot: int, pulse_ms: int | None = None) -> dict:
        """ARM then FIRE at once, for a mission whose file the operator approved (never for a page)."""
        r = self.arm(client, layer, slot)
        return self.fire(client, layer, slot, r["confirm_code"], pulse_ms)

    def _not_latched(self) -> None:
        """Refused while the emergency stop is engaged (checked again once the link is held)."""
        with self.telemetry.lock:
            if self.telemetry.estop:
                raise Refused("emergency stop is engaged: clear it first")

    def emergency_stop(self, client: str) -> dict:
        """ESTOP: the board cuts every solenoid at once (a pulse under way too), sends the servos to
        neutral, drops any arming and latches; the console locks START/ARM/FIRE too, until the
        controlling page clears it (CLEAR). The host's lock is set first, so that nothing is sent
        after the ESTOP even if the board cannot be reached."""
        t = self.telemetry
        with t.lock:
            t.estop = True
            t.estop_presses += 1
            t.arming = None
        # At once, not behind a transaction that holds the link (a FIRE being retried, a tare, a
        # mission's command): one ESTOP frame written straight to the port, then the confirmed one.
        early = self.link_loop.device
        if early is not None:
            early.send_estop()
        self.missions.abort("emergency stop")
        t.note("command", "EMERGENCY STOP: ESTOP (solenoids cut, servos to neutral, arming dropped, latched)",
               source=client)
        with self.link_loop.io:
            d = self._device()
            d.estop()
            self.link_loop.poll_status(uptime=False)
        with t.lock:
            sol = t.status is not None and t.status.solenoid_on
            latched = t.status is not None and t.status.estop
        t.note("reply", "EMERGENCY STOP: OK; servos at neutral, solenoids " + ("STILL ON" if sol else "off")
               + (", the board's latch set" if latched else ""), source=client)
        return {"ok": True, "solenoid_on": sol, "board_latched": latched}

    def _cmd_mission_abort(self, client: str, msg: dict) -> dict:
        if not self.missions.abort(f"aborted by page {client}"):
            raise Refused("no mission is running")
        self.telemetry.note("command", "mission abort: every layer stops", source=client)
        return {"ok": True}

    def _cmd_clear_estop(self, client: str, msg: dict) -> dict:
        t = self.telemetry
        with t.lock:
            presses = t.estop_presses
        with self.link_loop.io:
            d = self._device()
            self._sent(client, "CLEAR (emergency stop)")
            d.clear_estop()
            self.link_loop.poll_status(uptime=False)
            with t.lock:
                if t.estop_presses != presses:  # pressed again meanwhile: that one stands
                    raise Refused("the emergency stop was pressed again while clearing: clear it once more")
                t.estop = False
        t.note("info", "emergency stop cleared (board and console)", source=client)
        return {"ok": True}

    def take_control(self, client: str) -> dict:
        t = self.telemetry
        with t.lock:
            if client not in t.clients:
                raise Refused("unknown page")
            old, t.controller = t.controller, client
            t.clients[client].heartbeat = time.monotonic()
            t.arming = None
        t.note("info", f"page {client} took control" + (f" from {old}" if old and old != client else ""),
               source=client)
        return {"ok": True, "role": "controller"}

    def _cmd_release(self, client: str, msg: dict) -> dict:
        t = self.telemetry
        with t.lock:
            t.controller, t.arming = None, None
        t.note("info", f"page {client} released control", source=client)
        return {"ok": True, "role": "viewer"}


def _stroke_preset(values: Iterable[float]) -> tuple[float, float, float]:
    """A preset's (rise, fall, hold) [s] as the 3-tuple the presets hold."""
    rise, fall, hold = values
    return (rise, fall, hold)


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
