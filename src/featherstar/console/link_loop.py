"""The link of a console session: the driver, and the background thread that keeps the link.

:class:`LinkLoop` owns the ``Device`` (``device``, None while the link is down) and ``io``, the lock
that serialises the driver between its thread and the page commands. Its thread (``_run``) polls
the board's STATUS every ``poll_interval`` [s] while the link is fed (a page controls the session,
or a mission holds it: :meth:`Telemetry.fed`); each poll is a valid frame, so it also feeds the
board's watchdog, and once a second it also asks the board's uptime (HEARTBEAT). It files the board's
events and load-cell samples in the :class:`~featherstar.console.telemetry.Telemetry`, notices
resets (BOOT, a new HELLO, or the uptime going back) and reopens a lost link once a second.

When the link is not fed and a stroke runs, the host sends nothing at all, so the board's watchdog
stops the stroke and cuts the solenoids within its period; the loop only listens for the WATCHDOG
event (and polls once per watchdog period in case it was lost).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

from featherstar.console.telemetry import Telemetry
from featherstar.device import protocol as P
from featherstar.device.config import SafetyConfig
from featherstar.device.driver import Device
from featherstar.device.errors import DeviceError

log = logging.getLogger("featherstar.console.session")  # the session's log, as before the split


def drain(device: Device) -> None:
    """Read what the board sent without sending anything (events and samples are filed by the
    driver). The driver has no public call for this; its ``_poll`` is the one that files them."""
    device._poll(0.0)


class LinkLoop:
    """The driver of a session and the thread that keeps its link.

    Args:
        telemetry: where the board's state, events, samples and notes go.
        url: the board (anything ``Device`` opens).
        timeout: seconds to wait for each reply.
        poll_interval: seconds between STATUS polls while the link is fed [s].
        safety: detach and watchdog limits sent to the board at every (re)connect, so the host
            knows the watchdog period (``watchdog_ms``) it relies on.
        device_factory: builds the Device.
    """

    def __init__(self, telemetry: Telemetry, url: str, *, timeout: float, poll_interval: float,
                 safety: SafetyConfig, device_factory: Callable[..., Device] = Device):
        self.telemetry = telemetry
        self.url = url
        self.timeout = timeout
        self.poll_interval = poll_interval
        self.safety = safety
        self.watchdog_ms = safety.watchdog_ms
        self._factory = device_factory
        self.io = threading.RLock()
        self.device: Device | None = None
        self._events_seen = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # ---- life ------------------------------------------------------------------------
    def connect(self) -> None:
        """Open the board (DeviceError if it cannot be reached), send the safety limits, and, on a
        rig build, tare the load cell and turn its samples on."""
        t = self.telemetry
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
        with self.io:
            self.device = d
            self._events_seen = len(d.events)
            if info.rig:
                d.tare(16)
                d.telemetry(True)
        t.connected(info, st, up, time.monotonic())
        t.note("link", f"connected to {self.url}: protocol {info.protocol[0]}.{info.protocol[1]}, firmware "
                       f"{'.'.join(map(str, info.firmware))}{' (rig build)' if info.rig else ''}",
               firmware=list(info.firmware), rig=info.rig)

    def start(self) -> None:
        """Start the loop's thread."""
        self._thread = threading.Thread(target=self._run, name="console-session", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop the loop; stop any stroke (neutral servos) and close the board."""
        t = self.telemetry
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        with self.io:
            if self.device is not None:
                try:
                    if t.status is None or t.status.running:
                        self.device.stop()
                        t.note("command", "STOP (console closing)", source="console")
                except DeviceError as exc:
                    t.note("error", f"STOP at close failed: {exc}")
                self.drain_events()
                self.device.close()
                self.device = None
        with t.lock:
            t.link = "closed"

    # ---- the loop --------------------------------------------------------------------
    def _run(self) -> None:
        t = self.telemetry
        next_hb = 0.0
        next_try = 0.0
        while not self._stop.is_set():
            t0 = time.monotonic()
            try:
                if self.device is None:
                    if t0 >= next_try:
                        next_try = t0 + 1.0
                        try:
                            self.connect()
                            self._board_reset("the link was reopened")
                        except (DeviceError, OSError) as exc:
                            with t.lock:
                                t.link = "down"
                            log.debug("reconnect to %s failed: %s", self.url, exc)
                else:
                    self._tick(t0, t0 >= next_hb)
                    if t0 >= next_hb:
                        next_hb = t0 + 1.0
            except DeviceError as exc:
                t.note("error", f"link to {self.url} lost: {exc}")
                with self.io:
                    if self.device is not None:
                        self.device.close()
                        self.device = None
                with t.lock:
                    t.link, t.arming = "down", None
            self._stop.wait(max(0.0, self.poll_interval - (time.monotonic() - t0)))

    def _tick(self, now: float, uptime: bool) -> None:
        t = self.telemetry
        with t.lock:
            running = t.status is not None and t.status.running
            since = t.silent_since
        if running and not t.fed():
            # Silence: nothing goes to the board, so its watchdog takes over. Check once per
            # watchdog period (a poll is a frame, so it would feed the watchdog if sent more often).
            if since is None:
                with t.lock:
                    t.silent_since = since = now
                    t.link = "silent"
                t.note("link", "no page feeds the link: sending nothing, the board's watchdog will stop the stroke")
            with self.io:
                if self.device is None:
                    return
                drain(self.device)
                tripped = self.drain_events()
                if tripped or now - since > self.watchdog_ms / 1000 + 0.5:
                    self.poll_status(uptime=False)
                    with t.lock:
                        st = t.status
                        if st is None:
                            raise RuntimeError("the board's status is unknown right after polling it")
                        t.silent_since = None if not st.running else now
            return
        with self.io:
            if self.device is None:
                return
            self.poll_status(uptime)
        with t.lock:
            if t.silent_since is not None:
                t.silent_since = None
            t.link = "connected"

    def poll_status(self, uptime: bool) -> None:
        """Ask the board's STATUS (and its uptime if ``uptime``); file it, the samples and the
        events that came with it, and set the board up again if it restarted. Call it holding ``io``."""
        t = self.telemetry
        d = self.device
        if d is None:
            raise RuntimeError(f"cannot poll the board at {self.url}: not connected")
        info = d.info
        st = d.status()
        up = d.heartbeat() if uptime else None
        now = time.monotonic()
        samples = d.take_samples()
        reset = self.drain_events()
        old, restarted = t.update_status(info, st, up, now)
        reset = reset or restarted
        t.add_samples(samples, now)
        if reset:
            self._board_reset("the board restarted")
        t.record_status(st, up, now)
        if old is not None and old.running and not st.running and not reset:
            log.debug("board stopped running")

    def drain_events(self) -> bool:
        """File the driver's new board events in the log; True if one was WATCHDOG or BOOT."""
        t = self.telemetry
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
            t.note("event", text, mono=when, event=name, arg=arg)
            if code == P.Event.WATCHDOG:
                t.watchdog_event()
                hit = True
            elif code == P.Event.BOOT:
                hit = True
        return hit

    def _board_reset(self, why: str) -> None:
        t = self.telemetry
        t.board_reset()
        t.note("link", f"{why}: its session, strokes and arming are gone (the driver handshook again); "
                       "set the strokes again")
        d = self.device
        try:
            if d is not None:
                d.set_safety(self.safety)
                if d.info is not None and d.info.rig:
                    d.telemetry(True)
        except DeviceError as exc:
            t.note("error", f"setting the board up again after the reset failed: {exc}")
