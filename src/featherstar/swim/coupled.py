"""A coupled swim (``SwimOptions.feathers == "flexible"``): run ``featherstar.swim.flexible``'s
kernel and return the trajectory Dataset of ``featherstar.swim.simulate.swim``, with each layer's
feather root force and tip position and the body's acceleration added."""

from __future__ import annotations

import logging

import numpy as np
import xarray as xr

from featherstar.errors import SimulationDiverged
from featherstar.integrate.compile_notice import announce_compile
from featherstar.robot.configuration import Configuration
from featherstar.swim import flexible, layout
from featherstar.swim.events import Event
from featherstar.swim.start import STARTS, robot_radius, tank_bounds
from featherstar.swim.trajectory import trajectory_dataset

log = logging.getLogger(__name__)

STOP_REASONS = {flexible.STOP_NONE: "end", flexible.STOP_WALL: "wall", flexible.STOP_FLOOR: "floor",
                flexible.STOP_DIVERGED: "diverged"}


def run_rod(config: Configuration, opts, events: list[Event], held_speed: float | None = None):
    """(samples (k, columns of ``featherstar.swim.flexible``), final state, stop flag, plan) of a
    coupled rod run; ``held_speed``: the body held at that speed along its thrust axis [m/s]."""
    radius = robot_radius(config)
    lo, hi, p0 = tank_bounds(opts, radius)
    plan = flexible.plan_rod(config, opts, events, (float(lo[2]), float(hi[2])), radius, float(p0[2]), held_speed)
    total = flexible.step_at(opts.duration, plan.steps_per_period, plan.period, plan.inputs.rows[0])
    mean_step = plan.period / plan.steps_per_period
    every = max(1, int(round(opts.sample_dt / mean_step)))
    with announce_compile(flexible.integrate_rod, "the coupled swimming kernel"):
        samples, y, stop = flexible.integrate_rod(plan.y0, plan.n, plan.m, plan.inputs, total, every)
    log.debug("coupled rod: %d steps of %.3g ms on average, stop %s", total, 1e3 * mean_step, STOP_REASONS[stop])
    return samples, y, stop, plan


def swim_flexible(config: Configuration, opts, events: list[Event]) -> xr.Dataset:
    """The coupled rod swim of ``config`` (see ``featherstar.swim.simulate.swim``)."""
    from featherstar.swim.thrust import layer_thrust

    samples, _, stop, plan = run_rod(config, opts, events)
    if stop == flexible.STOP_DIVERGED:
        raise SimulationDiverged(f"coupled swim of {config} diverged before t = {samples[-1, 0]:.3f} s")
    t = samples[:, flexible.S_TIME]
    body = plan.inputs.body
    data = np.zeros((len(t), 1 + layout.N_STATE))
    data[:, 0] = t                                       # the rod: x = y = 0, z from the start height
    data[:, 3] = body[flexible.R_Z0] + body[flexible.R_AXIS] * samples[:, flexible.S_X]
    data[:, 4:8] = STARTS[opts.start or "down"]
    data[:, 8 + 2] = samples[:, flexible.S_V]           # along the body's z axis, its thrust axis
    applied = [e for e in events if e.time <= t[-1] + 1e-9]
    counts = plan.inputs.counts
    n_att = np.full(len(t), int(counts[0].sum()))
    for k, e in enumerate(applied):
        n_att[t >= e.time - 0.5 * plan.period / plan.steps_per_period] = int(counts[k + 1].sum())
    final = config
    for e in applied:
        final = final.shed([(e.layer, e.slot)])
    th = [layer_thrust(layer, "mean", "feather", opts.servo, False, opts.servo_speed_scale, opts.model)
          for layer in config.robot.layers]
    ds = trajectory_dataset(data, n_att, config, final, applied, opts, th, stop, plan.period / plan.steps_per_period)
    L = config.robot.n_layers
    cols = samples[:, flexible.N_HEAD:].reshape(len(t), L, flexible.N_LAYER_COLS)
    ds = ds.assign_coords(plane=["radial", "axial"])
    ds["feather_root_force"] = (("time", "layer", "plane"), cols[:, :, [flexible.L_FX, flexible.L_FZ]])
    ds["feather_tip_position"] = (("time", "layer", "plane"), cols[:, :, [flexible.L_TIPX, flexible.L_TIPZ]])
    ds["body_acceleration"] = (("time",), samples[:, flexible.S_A])
    ds["plane"].attrs.update(units="1", long_name="direction in a feather's plane: radial (along the feather at "
                             "rest, outwards), axial (its slot's thrust direction)")
    ds["feather_root_force"].attrs.update(units="N", long_name="force of one feather of the layer on the body at "
                                          "its root (its own weight, buoyancy and inertia included)")
    ds["feather_tip_position"].attrs.update(units="m", long_name="tip of one feather of the layer relative to its "
                                            "root, in the feather's plane")
    ds["body_acceleration"].attrs.update(units="m s-2", long_name="acceleration of the body along its thrust axis")
    ds.attrs.update(feathers="flexible", chain_elements=plan.n)
    return ds
