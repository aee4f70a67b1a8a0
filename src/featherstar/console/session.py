"""The host's state machine of a console session: it owns the driver, and pages are views of it.

:class:`ConsoleSession` is the one object the server, the command line and missions use. It is
made of three parts, one purpose each:

- :class:`~featherstar.console.link_loop.LinkLoop` (``link_loop``): the driver and the background
  thread that polls the board's STATUS at ``poll_interval`` while a page controls the session (each
  poll is a valid frame, so it also feeds the board's watchdog), collects board events and
  load-cell samples, notices resets (BOOT, or the uptime going back) and reconnects a lost link.
  When no page controls it (the controlling page closed, or its heartbeats stopped for
  ``page_timeout``) and a stroke runs, the host sends nothing at all, so the board's watchdog stops
  the stroke and cuts the solenoids within its period; the host only listens for the WATCHDOG
  event (and checks once per watchdog period).
- :class:`~featherstar.console.telemetry.Telemetry` (``telemetry``): what pages read (the board's
  status, the load-cell samples, the event log, strokes, arming, pages), under ``state_lock``.
- :class:`~featherstar.console.command_surface.CommandSurface` (``commands``): page control and
  every command, through the same driver calls as the CLI (``featherstar.device.Device``), after
  the checks in ``featherstar.console.commands``; the controller presets.

Two locks: ``link_loop.io`` serialises the driver (the loop and commands), ``state_lock`` guards
what pages read, and is never held during I/O, so a page's view never waits for the board.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from featherstar.console import commands as C
from featherstar.console.command_surface import PRESETS_WAIT_S, CommandSurface
from featherstar.console.link_loop import LinkLoop
from featherstar.console.recorder import Recorder
from featherstar.console.telemetry import Telemetry, slot_layout
from featherstar.device import protocol as P
from featherstar.device.config import SafetyConfig
from featherstar.device.driver import Device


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
        self.layout = slot_layout(robot)
        self.robot = robot
        self.safety = safety or SafetyConfig()
        self.telemetry = Telemetry(recorder, counts_per_newton=self.counts_per_newton, layout=self.layout, port=url,
                                   page_timeout=self.page_timeout)
        self.state_lock = self.telemetry.lock
        self.link_loop = LinkLoop(self.telemetry, url, timeout=self.timeout, poll_interval=self.poll_interval,
                                  safety=self.safety, device_factory=device_factory)
        from featherstar.console.mission_run import ConsoleMissions

        self.missions = ConsoleMissions(self)
        self.commands = CommandSurface(self.telemetry, self.link_loop, self.missions)

    # ---- what other modules read (each lives in one of the parts) --------------------
    @property
    def device(self) -> Device | None:
        """The board's driver (None while the link is down)."""
        return self.link_loop.device

    @property
    def status(self) -> P.BoardStatus | None:
        """The board's last STATUS (read it under ``state_lock``)."""
        return self.telemetry.status

    @property
    def estop(self) -> bool:
        """Whether the emergency stop is engaged (START/ARM/FIRE locked)."""
        return self.telemetry.estop

    @property
    def presets(self) -> dict[int, tuple[float, float, float]]:
        """Controller presets: number -> (rise, fall, hold) [s] (read it under ``state_lock``)."""
        return self.telemetry.presets

    @property
    def resets(self) -> int:
        """Board resets seen."""
        return self.telemetry.resets

    @property
    def watchdog_events(self) -> int:
        """WATCHDOG events the board sent."""
        return self.telemetry.watchdog_events

    @property
    def cycle_mean_N(self) -> float | None:
        """Mean thrust [N] of the last complete stroke cycle (rig builds)."""
        return self.telemetry.cycle_mean_N

    @property
    def cycle_mean_of(self) -> int | None:
        """The cycle ``cycle_mean_N`` is the mean of."""
        return self.telemetry.cycle_mean_of

    # ---- life ------------------------------------------------------------------------
    def open(self, load_presets: bool = True) -> ConsoleSession:
        """Open the board (DeviceError if it cannot be reached) and start the loop thread.

        ``load_presets``: compute controller 3's preset in the background (feather simulations);
        a mission from the command line needs no presets and leaves it out, so that no simulation
        competes with its timing.
        """
        self.commands.source_presets()
        self.link_loop.connect()
        if load_presets:
            self.commands.load_presets_in_background()
        self.link_loop.start()
        return self

    def close(self) -> None:
        """Stop the loop; stop any stroke (neutral servos) and close the board and the record."""
        if self.missions.abort("the console is closing"):
            self.missions.join()
        self.link_loop.close()
        if self.recorder is not None:
            self.recorder.close()

    def __enter__(self) -> ConsoleSession:  # noqa: PYI034 - open() returns self
        return self.open()

    def __exit__(self, *exc) -> None:
        self.close()

    def wait_presets(self, timeout: float = PRESETS_WAIT_S) -> None:
        """Wait for the background preset computation (see :meth:`CommandSurface.wait_presets`)."""
        self.commands.wait_presets(timeout)

    # ---- pages -----------------------------------------------------------------------
    def connect(self, client: str) -> str:
        """A page opened; it controls the session if nobody does. Returns its role."""
        return self.commands.connect(client)

    def disconnect(self, client: str) -> None:
        """A page closed. If it controlled the session, its heartbeats stop with it."""
        self.commands.disconnect(client)

    def role(self, client: str) -> str:
        return self.telemetry.role(client)

    def page_heartbeat(self, client: str) -> None:
        self.commands.page_heartbeat(client)

    def hold(self, holder: str, on: bool) -> None:
        """A program (a mission) keeps the link fed without a page while ``on``."""
        self.commands.hold(holder, on)

    def fed(self) -> bool:
        """Whether the host keeps the board's watchdog fed now."""
        return self.telemetry.fed()

    # ---- the log and the view --------------------------------------------------------
    def note(self, kind: str, text: str, *, mono: float | None = None, record: bool = True, **fields: Any) -> dict:
        """Add an entry to the event log (and the record); returns it."""
        return self.telemetry.note(kind, text, mono=mono, record=record, **fields)

    def log_since(self, cursor: int) -> list[dict]:
        return self.telemetry.log_since(cursor)

    def samples_since(self, cursor: int) -> list[tuple[int, float, float, int]]:
        return self.telemetry.samples_since(cursor)

    def snapshot(self, client: str | None = None) -> dict:
        """The state pages show (no secrets: the board's arming token never leaves the host)."""
        return self.telemetry.snapshot(client, watchdog_ms=self.link_loop.watchdog_ms, mission=self.missions.snapshot)

    # ---- commands --------------------------------------------------------------------
    def command(self, client: str, msg: Any) -> dict:
        """Run one page message (see :meth:`CommandSurface.command`); never raises for bad input."""
        return self.commands.command(client, msg)

    def set_stroke(self, client: str, layer: int, req: C.StrokeRequest) -> dict:
        return self.commands.set_stroke(client, layer, req)

    def start(self, client: str, layers: tuple[int, ...]) -> dict:
        """Start ``layers`` (with those already running, restarted with them in phase)."""
        return self.commands.start(client, layers)

    def stop(self, client: str, layers: tuple[int, ...] | None = None) -> dict:
        """Stop ``layers`` (None: all)."""
        return self.commands.stop(client, layers)

    def arm(self, client: str, layer: int, slot: int) -> dict:
        """ARM ``layer:slot``; returns the window and the confirmation code FIRE must carry."""
        return self.commands.arm(client, layer, slot)

    def fire(self, client: str, layer: int, slot: int, code: str, pulse_ms: int | None = None) -> dict:
        """FIRE the slot this page armed, inside the board's window, with the code ARM gave it."""
        return self.commands.fire(client, layer, slot, code, pulse_ms)

    def detach(self, client: str, layer: int, slot: int, pulse_ms: int | None = None) -> dict:
        """ARM then FIRE at once, for a mission whose file the operator approved (never for a page)."""
        return self.commands.detach(client, layer, slot, pulse_ms)

    def emergency_stop(self, client: str) -> dict:
        """Stop both layers, drop any arming, and lock START/ARM/FIRE until cleared."""
        return self.commands.emergency_stop(client)

    def take_control(self, client: str) -> dict:
        return self.commands.take_control(client)
