"""The trajectory Dataset of a swim and the angles read from it (heading, yaw turn).

``trajectory_dataset`` turns a swim's samples [t, state (13)] into the Dataset that
``featherstar.swim.simulate.swim`` returns (every variable with units and a long name).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from featherstar.swim import kernel
from featherstar.swim.heading import travel_turns

STOP_REASONS = {kernel.STOP_NONE: "end", kernel.STOP_WALL: "wall", kernel.STOP_FLOOR: "floor",
                kernel.STOP_DIVERGED: "diverged"}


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


def trajectory_dataset(data, n_att, config, final, events, opts, th, stop, dt) -> xr.Dataset:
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
