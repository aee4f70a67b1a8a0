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
from featherstar.errors import SimulationDiverged, require_choice, require_positive
from featherstar.robot.configuration import Configuration
from featherstar.swim import kernel, layout
from featherstar.swim.events import Event, validate_events
from featherstar.swim.heading import travel_turns
from featherstar.swim.model import feather_arrays, mass_properties
from featherstar.swim.thrust import THRUST_MODES, THRUST_SOURCES, layer_thrust

log = logging.getLogger(__name__)

MODES = tuple(layout.MODES)
FEATHER_DRAG = layout.FEATHER_DRAG
FEATHERS = layout.FEATHERS
STARTS = {"horizontal": (math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0),   # body z -> world +x
          "down": (0.0, 1.0, 0.0, 0.0),                                             # body z -> world -z
          "up": (1.0, 0.0, 0.0, 0.0)}
STOP_REASONS = {kernel.STOP_NONE: "end", kernel.STOP_WALL: "wall", kernel.STOP_FLOOR: "floor",
                kernel.STOP_DIVERGED: "diverged"}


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
    if opts.mode != "rod":
        raise ValueError(f"the flexible feather model swims on the rod only in this version (mode 'rod'), got mode "
                         f"{opts.mode!r}; free swimming takes the feather tables (--feathers tables)")
    if (opts.start or "down") not in ("down", "up") or opts.start_tilt_deg != 0.0:
        raise ValueError(f"the flexible feather model on the rod needs the thrust axis along the rod (start 'down' or "
                         f"'up', no tilt), got start {opts.start!r}, tilt {opts.start_tilt_deg!r} deg")
    if opts.thrust_source != "feather":
        raise ValueError(f"the flexible feather model simulates the feathers: thrust source 'feather', not "
                         f"{opts.thrust_source!r}")


def robot_radius(config: Configuration) -> float:
    """Radius of a sphere round the robot [m]: largest slot radius plus its feather length."""
    return max(s.radius + layer.feather_length for layer in config.robot.layers for s in layer.slots)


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
    """Simulate ``config`` swimming; returns a trajectory Dataset (see :func:`_dataset`).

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
    y[3:7] = _tilted(STARTS[start], opts.start_tilt_deg)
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
    return _dataset(data, np.concatenate(attached_count), config, cur, events[:ei], opts, th, stop, dt)


def tank_bounds(opts: SwimOptions, radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lowest, highest position of the body origin (3,) [m], start position (3,) [m]) in the
    tank of ``opts`` for a robot of ``radius`` [m] (unbounded without a tank); ValueError when
    the tank is too small."""
    if opts.tank is None:
        return np.full(3, -np.inf), np.full(3, np.inf), np.zeros(3)
    lx, ly, lz = opts.tank
    if 2 * radius >= min(lx, ly) or 2 * radius >= lz:
        raise ValueError(f"tank {list(opts.tank)} m is too small for a robot of radius {radius:.3f} m")
    lo, hi = np.array([-lx / 2, -ly / 2, -lz]), np.array([lx / 2, ly / 2, 0.0])
    return lo, hi, np.array([0.0, 0.0, -radius - 1e-3 if opts.mode == "rod" else -lz / 2])


def _tilted(q, tilt_deg: float) -> tuple[float, ...]:
    """Quaternion ``q`` [w, x, y, z] (body -> world) turned by ``tilt_deg`` about the world y axis."""
    h = math.radians(tilt_deg) / 2
    a0, a2 = math.cos(h), math.sin(h)                    # rotation about world y: [cos, 0, sin, 0]
    w, x, y, z = q
    return (a0 * w - a2 * y, a0 * x + a2 * z, a0 * y + a2 * w, a0 * z - a2 * x)


def _axis_world(q: np.ndarray) -> np.ndarray:
    """(n, 3) world direction of the body thrust axis for quaternions (n, 4)."""
    w, x, y, z = q.T
    return np.stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)], axis=1)


def _xaxis_world(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q.T
    return np.stack([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)], axis=1)


def heading(q: np.ndarray) -> np.ndarray:
    """(n,) heading [rad], unwrapped: the azimuth of the thrust axis's horizontal projection, or of
    the body x axis where the thrust axis is within ~6 deg of vertical (|horizontal part| < 0.1)."""
    a = _axis_world(q)
    b = _xaxis_world(q)
    use_a = np.hypot(a[:, 0], a[:, 1]) >= 0.1
    hx = np.where(use_a, a[:, 0], b[:, 0])
    hy = np.where(use_a, a[:, 1], b[:, 1])
    return np.unwrap(np.arctan2(hy, hx))


def yaw_turn(t: np.ndarray, q: np.ndarray, omega_body: np.ndarray) -> np.ndarray:
    """(n,) rotation [rad] about the world vertical since t[0]: the time integral (trapezoid over
    the samples) of the world-z component of the angular velocity, for times t (n,) [s],
    quaternions q (n, 4) and body angular velocities omega_body (n, 3) [rad/s].

    For a horizontal thrust axis this is the change of its azimuth; unlike the azimuth it stays
    defined when the axis passes through the vertical, and a loop in a vertical plane adds 0."""
    w, x, y, z = np.asarray(q, dtype=float).T
    third_row = np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=1)
    rate = np.einsum("ni,ni->n", third_row, np.asarray(omega_body, dtype=float))
    out = np.zeros(len(rate))
    if len(rate) > 1:
        out[1:] = np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(t))
    return out


#: units and long_name of the trajectory's variables (travel_heading and climb_angle: in _dataset).
_ATTRS = {
    "time": ("s", "time since the start of the swim"),
    "xyz": ("1", "world axis (z up)"),
    "wxyz": ("1", "quaternion component"),
    "dof": ("1", "body degree of freedom: u, v, w surge/sway/heave, p, q, r roll/pitch/yaw rate"),
    "layer": ("1", "layer of feathers, 1-based"),
    "position": ("m", "position of the body origin in the world frame"),
    "quaternion": ("1", "body-to-world rotation quaternion (w, x, y, z)"),
    "thrust_axis": ("1", "unit thrust axis of the body in the world frame"),
    # Mixed units along dof (a 6-vector, as the model integrates it): u, v, w in m/s; p, q, r in rad/s.
    "velocity_body": ("m s-1 (u, v, w); rad s-1 (p, q, r)", "body-frame velocity: linear (u, v, w), angular (p, q, r)"),
    "velocity_world": ("m s-1", "velocity of the body origin in the world frame"),
    "speed": ("m s-1", "speed of the body origin"),
    "heading": ("rad", "azimuth of the thrust axis (or body x axis near vertical), unwrapped"),
    "yaw_turn": ("rad", "rotation about the world vertical since the start"),
    "n_attached": ("1", "feathers attached"),
    "event_time": ("s", "time of the event"),
    "event_kind": ("1", "kind of the event (detach, layer_off, layer_on)"),
    "event_layer": ("1", "layer of the event, 1-based"),
    "event_slot": ("1", "slot of the event, 1-based (0: a whole layer)"),
    "layer_mean_thrust": ("N", "mean thrust of one feather of the layer"),
    "layer_periodic": ("1", "the layer's feather thrust reached its periodic state"),
    "layer_remaining_drift": ("1", "estimated remaining relative drift of the layer's cycle-mean thrust"),
    "layer_zero_thrust_speed": ("m s-1", "stream speed at which the layer's feather's mean thrust reaches 0 "
                                "(stream model; NaN otherwise)"),
}


def _dataset(data, n_att, config, final, events, opts, th, stop, dt) -> xr.Dataset:
    t = data[:, 0]
    pos = data[:, 1:4]
    q = data[:, 4:8]
    nu = data[:, 8:14]
    R = np.stack([kernel.quat_to_matrix(qq) for qq in q])
    vworld = np.einsum("nij,nj->ni", R, nu[:, :3])
    turns = travel_turns(vworld)
    ds = xr.Dataset(
        data_vars=dict(
            position=(("time", "xyz"), pos),
            quaternion=(("time", "wxyz"), q),
            thrust_axis=(("time", "xyz"), _axis_world(q)),
            velocity_body=(("time", "dof"), nu),
            velocity_world=(("time", "xyz"), vworld),
            speed=(("time",), np.linalg.norm(vworld, axis=1)),
            heading=(("time",), heading(q)),
            yaw_turn=(("time",), yaw_turn(t, q, nu[:, 3:])),
            travel_heading=(("time",), turns.heading),
            climb_angle=(("time",), turns.climb),
            n_attached=(("time",), n_att),
            event_time=(("event",), np.array([e.time for e in events], dtype=float)),
            event_kind=(("event",), np.array([e.kind for e in events], dtype=object).astype(str)),
            event_layer=(("event",), np.array([e.layer for e in events], dtype=np.int64)),
            event_slot=(("event",), np.array([e.slot for e in events], dtype=np.int64)),
            layer_mean_thrust=(("layer",), np.array([x.mean for x in th])),
            layer_periodic=(("layer",), np.array([x.periodic for x in th])),
            layer_remaining_drift=(("layer",), np.array([x.remaining_drift for x in th])),
            layer_zero_thrust_speed=(("layer",), np.array([x.zero_thrust_speed for x in th])),
        ),
        coords=dict(time=t, xyz=["x", "y", "z"], wxyz=["w", "x", "y", "z"],
                    dof=["u", "v", "w", "p", "q", "r"], layer=np.arange(1, config.robot.n_layers + 1)),
        attrs=dict(robot=config.robot.name, attached_start=str(config), attached_end=str(final), mode=opts.mode,
                   thrust=opts.thrust, thrust_source=opts.thrust_source, servo=int(opts.servo),
                   feather_drag=opts.feather_drag, feathers=opts.feathers,
                   duration_s=opts.duration, stop_reason=STOP_REASONS[stop], time_step_s=dt),
    )
    for name, (units, long_name) in _ATTRS.items():
        ds[name].attrs.update(units=units, long_name=long_name)
    ds["travel_heading"].attrs.update(units="rad", long_name="azimuth of the horizontal direction of travel, "
                                      "unwrapped; NaN where the horizontal speed is not meaningful")
    ds["climb_angle"].attrs.update(units="rad", long_name="elevation of the direction of travel")
    return ds


def summary(ds: xr.Dataset) -> dict:
    """Numbers of a run: final position, mean speed, heading change, events, stop reason.

    ``heading_change_deg`` is the change of the horizontal direction of travel
    (:mod:`featherstar.swim.heading`), None with ``heading_undefined_reason`` when the run never
    moves horizontally; ``vertical_turn_deg`` the change of the climb angle and ``total_turn_deg``
    the angle swept by the 3-D direction of travel. ``yaw_turn_deg`` is the body's rotation about
    the world vertical (:func:`yaw_turn`), which is not a heading while the thrust axis is near
    vertical."""
    t = ds["time"].values
    pos = ds["position"].values
    elapsed = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    path = float(np.sum(np.linalg.norm(np.diff(pos, axis=0), axis=1)))
    disp = pos[-1] - pos[0]
    yaw = ds["yaw_turn"].values
    turns = travel_turns(ds["velocity_world"].values).as_dict()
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
    }
