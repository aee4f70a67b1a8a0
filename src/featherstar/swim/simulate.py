"""Simulate the robot swimming: 6-DOF (or along a rod), with detachment and layer events.

``swim(config, options, events)`` integrates :mod:`featherstar.swim.kernel` segment by segment:
each event changes the configuration (mass, inertia, added mass, drag, wrench) or a layer's
on/off flag, and the state carries over. Result: an xarray Dataset over time.
"""

from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np
import xarray as xr

from featherstar.constants import GRAVITY
from featherstar.errors import SimulationDiverged, require_choice, require_int_at_least, require_positive
from featherstar.robot.configuration import Configuration
from featherstar.swim import choices, kernel, layout
from featherstar.swim.events import Event, validate_events
from featherstar.swim.start import STARTS, robot_radius, tank_bounds, tilted
from featherstar.swim.heading import travel_turns
from featherstar.swim.trajectory import trajectory_dataset
from featherstar.swim.model import feather_arrays, mass_properties
from featherstar.swim.thrust import THRUST_MODES, THRUST_SOURCES, layer_thrust

log = logging.getLogger(__name__)

MODES = tuple(layout.MODES)
FEATHER_DRAG = choices.FEATHER_DRAG
FEATHERS = choices.FEATHERS
@dataclasses.dataclass(frozen=True)
class SwimOptions:
    """How a swim is simulated.

    Attributes:
        duration: run length [s], > 0.
        mode: ``free`` (6 DOF) or ``rod`` (sliding along a vertical rod, 1 DOF).
        thrust: ``mean`` (stroke-mean, fast) or ``resolved`` (periodic root force).
        thrust_source: ``feather`` (the feather simulator, per layer design and stroke) or ``robot``
            (the robot file's ``thrust_N``).
        servo: feather simulations through the servo model (True) or with an exact root (False).
        layers_on: layer numbers (1-based) that flap from t = 0 (None: all).
        start: initial attitude: ``horizontal`` (thrust axis along world +x), ``down``, ``up``;
            None: ``down`` in rod mode, ``horizontal`` in free mode.
        tank: (3,) tank size (x, y, z) [m] or None (unbounded). The robot starts at the middle in
            x, y and, in free mode, at mid-depth; in rod mode at the top, and stops at the floor.
        dt: integration step [s] (None: 0.01 s for mean thrust; resolved: the shorter ramp / 25, at most 0.01 s).
        sample_dt: output spacing [s].
        feather_drag: how a feather's thrust and drag meet the body's motion. ``quasi-steady``
            (default): still-water thrust, plus 1/2 rho C_n A |v_n| v_n per feather at its centre's
            normal speed v_n; ``flapping``: plus the cross term with the feather's own flapping,
            linear in v_n (see :mod:`featherstar.swim.model`); ``stream``: thrust, radial force
            and drag from the flexible chain flapping in a stream of speed v_n against its
            thrust (its thrust-speed tables, :mod:`featherstar.swim.thrust`), read at every step.
        radial_force: also apply the feathers' radial root force (default off; see
            :mod:`featherstar.swim.thrust`).
        buoyancy_centre: (3,) [m] to replace the robot file's centre of buoyancy (e.g. (0, 0, 0)
            for an attitude-neutral trim that keeps a horizontal start horizontal), or None.
        servo_speed_scale: factor > 0 on the servo model's no-load speed (with ``servo``; < 1 lags more).
        feather_drag_scale, body_drag_scale: factors > 0 on the feathers' drag coefficients and on the
            body's damping (for runs that vary the drag estimates within their uncertainty).
        start_tilt_deg: the start attitude turned by this angle [deg] about the world y axis.
        feathers: ``tables`` (default: each layer's thrust from a feather simulation beforehand,
            with ``feather_drag``'s model of the feathers' drag) or ``flexible`` (every feather
            a flexible chain riding the body, integrated with it: :mod:`featherstar.swim.flexible`;
            on the rod in this version).
        elements: chain elements of each flexible feather (``feathers == "flexible"``), >= 2.
        model: a model file (``featherstar.model.Model``) whose feather values and drag law the
            feather simulator uses for the thrust tables, or None (``swim --model-file`` also sets
            ``feather_drag_scale`` from its drag scale and the robot's body from its ``[body]``).
    """

    duration: float = 25.0
    mode: str = "free"
    thrust: str = "mean"
    thrust_source: str = "feather"
    servo: bool = False
    layers_on: tuple[int, ...] | None = None
    start: str | None = None
    tank: tuple[float, float, float] | None = None
    dt: float | None = None
    sample_dt: float = 0.05
    buoyancy_centre: tuple[float, float, float] | None = None
    radial_force: bool = False
    feather_drag: str = "quasi-steady"
    servo_speed_scale: float = 1.0
    feather_drag_scale: float = 1.0
    body_drag_scale: float = 1.0
    start_tilt_deg: float = 0.0
    model: object = None
    feathers: str = "tables"
    elements: int = 10

    def __post_init__(self) -> None:
        require_positive("servo speed scale", self.servo_speed_scale)
        require_positive("feather drag scale", self.feather_drag_scale)
        require_positive("body drag scale", self.body_drag_scale)
        if not math.isfinite(self.start_tilt_deg):
            raise ValueError(f"start tilt must be a finite angle in deg, got {self.start_tilt_deg!r}")
        require_positive("swim duration", self.duration, "s")
        require_choice("swim mode", self.mode, MODES)
        require_choice("thrust mode", self.thrust, THRUST_MODES)
        require_choice("thrust source", self.thrust_source, THRUST_SOURCES)
        require_choice("feather drag model", self.feather_drag, FEATHER_DRAG)
        require_choice("feather model", self.feathers, FEATHERS)
        require_int_at_least("chain elements", self.elements, 2)
        if self.feathers == "flexible":
            _check_flexible(self)
        if self.feather_drag == "stream" and self.thrust_source == "robot":
            raise ValueError("the stream feather model needs the feather simulator's thrust (thrust source "
                             "'feather'), not the robot file's constant thrust_N")
        if self.start is not None:
            require_choice("start attitude", self.start, STARTS)
        if self.tank is not None:
            if len(self.tank) != 3:
                raise ValueError(f"tank size must be three lengths X,Y,Z in m, got {self.tank!r}")
            for v in self.tank:
                require_positive("tank size", v, "m")
        if self.dt is not None:
            require_positive("time step", self.dt, "s")
        require_positive("sample spacing", self.sample_dt, "s")
        if self.buoyancy_centre is not None and (len(self.buoyancy_centre) != 3
                                                 or not np.all(np.isfinite(self.buoyancy_centre))):
            raise ValueError(f"buoyancy centre must be three finite numbers in m, got {self.buoyancy_centre!r}")


def _check_flexible(opts: SwimOptions) -> None:
    """ValueError naming what the flexible feather model cannot do in this version."""
    if opts.mode == "rod" and ((opts.start or "down") not in ("down", "up") or opts.start_tilt_deg != 0.0):
        raise ValueError(f"the flexible feather model on the rod needs the thrust axis along the rod (start 'down' or "
                         f"'up', no tilt), got start {opts.start!r}, tilt {opts.start_tilt_deg!r} deg")
    if opts.thrust_source != "feather":
        raise ValueError(f"the flexible feather model simulates the feathers: thrust source 'feather', not "
                         f"{opts.thrust_source!r}")


def _setup(config: Configuration, on: np.ndarray, tables: dict, flapping: bool = False,
           feather_drag_scale: float = 1.0, body_drag_scale: float = 1.0) -> layout.SwimInputs:
    """The kernel's inputs for ``config`` with layers ``on`` (L,) bool and thrust ``tables`` (_tables)."""
    f = feather_arrays(config)
    cdrag = feather_drag_scale * np.column_stack([f.drag, f.drag_linear if flapping else np.zeros_like(f.drag)])
    if len(tables["inflow"]) > 1:   # the stream model: the chain's tables hold the drag along n
        cdrag = np.zeros_like(cdrag)
    mp = mass_properties(config, f)
    body = config.robot.body
    b = layout.pack_body(mp.mass, mp.displaced_water_mass, GRAVITY, mp.buoyancy_centre,
                         body_drag_scale * np.asarray(body.linear_damping),
                         body_drag_scale * np.asarray(body.quadratic_damping))
    return layout.pack(b, mp.M, f.root, f.centre, f.normal, f.radial, cdrag, f.layer, on, **tables)


def _tables(config: Configuration, opts: SwimOptions) -> tuple[dict, list]:
    stream = opts.feather_drag == "stream"
    th = [layer_thrust(layer, opts.thrust, opts.thrust_source, opts.servo, opts.radial_force, opts.servo_speed_scale,
                       opts.model, stream=stream, drag_scale=opts.feather_drag_scale) for layer in config.robot.layers]
    inflow = th[0].inflow        # every layer's tables share their speeds (STREAM_SPEEDS, or one)
    smax = max(t.axial.shape[1] for t in th)
    fz = np.zeros((len(th), len(inflow), smax))
    fx = np.zeros_like(fz)
    for j, t in enumerate(th):
        fz[j, :, :t.axial.shape[1]] = t.axial
        fx[j, :, :t.radial.shape[1]] = t.radial
    return dict(fz=fz, fx=fx, nsamp=np.array([t.axial.shape[1] for t in th], dtype=np.int64),
                period=np.array([t.period for t in th]), inflow=inflow), th


def swim(config: Configuration, options: SwimOptions | None = None, events: list[Event] | None = None) -> xr.Dataset:
    """Simulate ``config`` swimming; returns a trajectory Dataset
    (:func:`featherstar.swim.trajectory.trajectory_dataset`).

    Events are applied at the time step nearest their time; after an early stop (wall, floor)
    the events not reached are left out of the result.

    Raises:
        ValueError: bad options or events (naming the value).
        SimulationDiverged: the state became non-finite.
    """
    opts = options or SwimOptions()
    if opts.buoyancy_centre is not None:
        xb, yb, zb = opts.buoyancy_centre  # three numbers: SwimOptions checks them
        robot = dataclasses.replace(config.robot, body=dataclasses.replace(
            config.robot.body, buoyancy_centre=(float(xb), float(yb), float(zb))))
        config = Configuration(robot, config.attached)
    robot = config.robot
    events = validate_events(list(events or []), config, opts.duration)
    if opts.feathers == "flexible":
        from featherstar.swim.coupled import swim_flexible

        return swim_flexible(config, opts, events)
    on = np.ones(robot.n_layers, dtype=bool)
    if opts.layers_on is not None:
        on[:] = False
        on[[robot.layer_position(j) for j in opts.layers_on]] = True
    ramp = min(min(l.stroke.rise, l.stroke.fall) for l in robot.layers)
    dt = opts.dt or (0.01 if opts.thrust == "mean" else min(0.01, ramp / 25))
    if opts.duration < dt:
        raise ValueError(f"swim duration {opts.duration} s is shorter than the time step {dt} s")
    tables, th = _tables(config, opts)
    stride = max(1, int(round(opts.sample_dt / dt)))
    mode = layout.MODES[opts.mode]
    start = opts.start or ("down" if opts.mode == "rod" else "horizontal")
    radius = robot_radius(config)
    lo, hi, p0 = tank_bounds(opts, radius)
    y = np.zeros(layout.N_STATE)
    y[0:3] = p0
    y[3:7] = tilted(STARTS[start], opts.start_tilt_deg)
    t = 0.0
    cur = config
    samples: list[np.ndarray] = []
    attached_count: list[np.ndarray] = []
    stop = kernel.STOP_NONE
    bounds = [e.time for e in events] + [opts.duration]
    ei = 0
    for t_end in bounds:
        steps = int(round((t_end - t) / dt))
        if steps > 0:
            a = _setup(cur, on, tables, opts.feather_drag == "flapping", opts.feather_drag_scale, opts.body_drag_scale)
            out, y, t, stop = kernel.integrate(y, t, steps, dt, stride, mode, a, lo, hi, radius)
            samples.append(out if not samples else out[1:])
            attached_count.append(np.full(len(samples[-1]), cur.n_attached))
            if stop == kernel.STOP_DIVERGED:
                raise SimulationDiverged(f"swim of {config} diverged at t = {t:.3f} s; try a smaller --dt")
            if stop != kernel.STOP_NONE:
                break
        while ei < len(events) and events[ei].time <= t_end + 1e-12:
            e = events[ei]
            if e.kind == "detach":
                cur = cur.shed([(e.layer, e.slot)])
            else:
                on[robot.layer_position(e.layer)] = e.kind == "layer_on"
            ei += 1
    data = np.vstack(samples)
    # events after an early stop (wall, floor) never happened: only the applied ones are reported
    return trajectory_dataset(data, np.concatenate(attached_count), config, cur, events[:ei], opts, th, stop, dt)


def summary(ds: xr.Dataset) -> dict:
    """Numbers of a run: final position, mean speed, heading change, events, stop reason.

    ``heading_change_deg`` is the change of the horizontal direction of travel
    (:mod:`featherstar.swim.heading`), None with ``heading_undefined_reason`` when the run never
    moves horizontally; ``vertical_turn_deg`` the change of the climb angle and ``total_turn_deg``
    the angle swept by the 3-D direction of travel. ``yaw_turn_deg`` is the body's rotation about
    the world vertical (:func:`yaw_turn`), which is not a heading while the thrust axis is near
    vertical.

    A coupled run (``feathers`` flexible) surges to and fro within every stroke, so its path,
    mean speed and turns are those of the stroke-mean motion (``stroke_mean_velocity``) over the
    part of the run a whole stroke window covers; ``stroke_mean`` says so."""
    t = ds["time"].values
    pos = ds["position"].values
    elapsed = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    path = float(np.sum(np.linalg.norm(np.diff(pos, axis=0), axis=1)))
    disp = pos[-1] - pos[0]
    yaw = ds["yaw_turn"].values
    period = ds.attrs.get("stroke_period_s")
    velocity = ds["velocity_world"].values
    if period and elapsed > period:
        tm, velocity = stroke_mean_velocity(t, pos, float(period))
        path = float(np.sum(np.linalg.norm(velocity[:-1], axis=1) * np.diff(tm))) * elapsed / (tm[-1] - tm[0])
    turns = travel_turns(velocity).as_dict()
    events = [{"time_s": float(a), "kind": str(k), "layer": int(l), **({"slot": int(s)} if k == "detach" else {})}
              for a, k, l, s in zip(ds.event_time.values, ds.event_kind.values, ds.event_layer.values,
                                    ds.event_slot.values)]
    return {
        "attached_start": ds.attrs["attached_start"],
        "attached_end": ds.attrs["attached_end"],
        "final_position_m": [float(v) for v in pos[-1]],
        "mean_speed_m_s": path / elapsed if elapsed > 0 else 0.0,
        "mean_downward_speed_m_s": float(-disp[2] / elapsed) if elapsed > 0 else 0.0,
        "displacement_m": float(np.linalg.norm(disp)),
        **turns,
        "yaw_turn_deg": float(np.degrees(yaw[-1] - yaw[0])),
        "duration_s": elapsed,
        "stop_reason": ds.attrs["stop_reason"],
        "mode": ds.attrs["mode"],
        "thrust": ds.attrs["thrust"],
        "layer_mean_thrust_N": [float(v) for v in ds["layer_mean_thrust"].values],
        "layer_remaining_drift": [float(v) for v in ds["layer_remaining_drift"].values],
        "feather_drag": ds.attrs.get("feather_drag", "quasi-steady"),
        "feathers": ds.attrs.get("feathers", "tables"),
        "layer_zero_thrust_speed_m_s": [None if math.isnan(v) else float(v)
                                        for v in ds["layer_zero_thrust_speed"].values]
        if "layer_zero_thrust_speed" in ds else [],
        "events": events,
        "stroke_mean": bool(period and elapsed > period),
    }


def stroke_mean_velocity(t: np.ndarray, pos: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """(times (k,), world velocities (k, 3) [m/s]) of the stroke-mean motion: at each sample time t
    with a whole stroke window [t - T/2, t + T/2] inside the run, (x(t + T/2) - x(t - T/2)) / T,
    positions interpolated linearly between samples (t (n,) [s], pos (n, 3) [m], T [s])."""
    inside = (t >= t[0] + 0.5 * period) & (t <= t[-1] - 0.5 * period)
    tm = t[inside]
    ahead = np.column_stack([np.interp(tm + 0.5 * period, t, pos[:, a]) for a in range(3)])
    behind = np.column_stack([np.interp(tm - 0.5 * period, t, pos[:, a]) for a in range(3)])
    return tm, (ahead - behind) / period
