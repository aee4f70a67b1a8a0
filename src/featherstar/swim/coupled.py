"""A coupled swim (``SwimOptions.feathers == "flexible"``): run ``featherstar.swim.flexible``'s
kernel (the rod) or ``featherstar.swim.flexible_free``'s (free) and return the trajectory Dataset
of ``featherstar.swim.simulate.swim``, with each layer's (rod) or feather's (free) root force and
tip position and the body's acceleration added."""

from __future__ import annotations

import logging

import numpy as np
import xarray as xr

from featherstar.errors import SimulationDiverged
from featherstar.integrate.compile_notice import announce_compile
from featherstar.robot.configuration import Configuration
from featherstar.swim import flexible, flexible_free, layout
from featherstar.swim.events import Event
from featherstar.swim.start import STARTS, robot_radius, tank_bounds, tilted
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
    return _run(flexible.integrate_rod, "the coupled swimming kernel", opts, plan)


def _run(kernel, what: str, opts, plan):
    """(samples, final state, stop flag, plan) of ``kernel`` over ``opts.duration`` on the chains'
    plan; ValueError when the run is shorter than one step."""
    total = flexible.step_at(opts.duration, plan.steps_per_period, plan.period, plan.inputs.rows[0])
    mean_step = plan.period / plan.steps_per_period
    if total < 1:
        raise ValueError(f"swim duration {opts.duration:g} s is shorter than the chains' time step "
                         f"{mean_step:.3g} s (--feathers flexible)")
    every = max(1, int(round(opts.sample_dt / mean_step)))
    with announce_compile(kernel, what):
        samples, y, stop = kernel(plan.y0, plan.n, plan.m, plan.inputs, total, every)
    log.debug("%s: %d steps of %.3g ms on average, stop %s", what, total, 1e3 * mean_step, STOP_REASONS[stop])
    return samples, y, stop, plan


def run_free(config: Configuration, opts, events: list[Event], plan_only: bool = False):
    """(samples (k, columns of ``featherstar.swim.flexible_free``), final state, stop flag, plan)
    of a free coupled run; ``plan_only``: the plan alone, nothing run."""
    radius = robot_radius(config)
    lo, hi, p0 = tank_bounds(opts, radius)
    q0 = tilted(STARTS[opts.start or "horizontal"], opts.start_tilt_deg)
    plan = flexible_free.plan_free(config, opts, events, lo, hi, radius, p0, q0)
    if plan_only:
        return plan
    return _run(flexible_free.integrate_free, "the free coupled swimming kernel", opts, plan)


def _applied(config: Configuration, events: list[Event], t_end: float):
    """(the events applied before t_end, the configuration after them)."""
    applied = [e for e in events if e.time <= t_end + 1e-9]
    final = config
    for e in applied:
        if e.kind == "detach":
            final = final.shed([(e.layer, e.slot)])
    return applied, final


def _event_starts(plan) -> np.ndarray:
    """(E,) the start time [s] of the step at which each event applies in the kernel."""
    from featherstar.feather.layout import P_FALL, P_HOLD, P_NFALL, P_NHOLD, P_NRISE, P_RISE

    r = plan.inputs.rows[0]
    seg_steps = (int(r[P_NRISE]), int(r[P_NHOLD]), int(r[P_NFALL]), int(r[P_NHOLD]))
    seg_time = (float(r[P_RISE]), float(r[P_HOLD]), float(r[P_FALL]), float(r[P_HOLD]))
    return np.array([flexible.time_of(int(k), seg_steps, seg_time, plan.period) for k in plan.inputs.event_steps])


def _attached_counts(t, counts, applied, plan) -> np.ndarray:
    """Attached feathers at each sample time; counts (E + 1, ...) per stage."""
    n_att = np.full(len(t), int(counts[0].sum()))
    starts = _event_starts(plan)
    for k, _ in enumerate(applied):
        n_att[t >= starts[k] - 1e-12] = int(counts[k + 1].sum())
    return n_att


def _mean_thrust(config, opts):
    from featherstar.swim.thrust import layer_thrust

    return [layer_thrust(layer, "mean", "feather", opts.servo, False, opts.servo_speed_scale, opts.model)
            for layer in config.robot.layers]


def _plane_attrs(ds: xr.Dataset, what: str) -> None:
    ds["plane"].attrs.update(units="1", long_name="direction in a feather's plane: radial (along the feather at "
                             "rest, outwards), axial (its slot's thrust direction)")
    ds["feather_root_force"].attrs.update(units="N", long_name=f"force of {what} on the body at its root (its own "
                                          "weight, buoyancy and inertia included)")
    ds["feather_tip_position"].attrs.update(units="m", long_name=f"tip of {what} relative to its root, in the "
                                            "feather's plane")


def swim_flexible(config: Configuration, opts, events: list[Event]) -> xr.Dataset:
    """The coupled swim of ``config`` on the rod or free (see ``featherstar.swim.simulate.swim``)."""
    if opts.mode == "free":
        return swim_flexible_free(config, opts, events)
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
    applied, final = _applied(config, events, float(t[-1]))
    n_att = _attached_counts(t, plan.inputs.counts, applied, plan)
    ds = trajectory_dataset(data, n_att, config, final, applied, opts, _mean_thrust(config, opts), stop,
                            plan.period / plan.steps_per_period)
    L = config.robot.n_layers
    cols = samples[:, flexible.N_HEAD:].reshape(len(t), L, flexible.N_LAYER_COLS)
    ds = ds.assign_coords(plane=["radial", "axial"])
    ds["feather_root_force"] = (("time", "layer", "plane"), cols[:, :, [flexible.L_FX, flexible.L_FZ]])
    ds["feather_tip_position"] = (("time", "layer", "plane"), cols[:, :, [flexible.L_TIPX, flexible.L_TIPZ]])
    ds["body_acceleration"] = (("time",), samples[:, flexible.S_A])
    _plane_attrs(ds, "one feather of the layer")
    ds["body_acceleration"].attrs.update(units="m s-2", long_name="acceleration of the body along its thrust axis")
    ds.attrs.update(feathers="flexible", chain_elements=plan.n, stroke_period_s=plan.period)
    return ds


def swim_flexible_free(config: Configuration, opts, events: list[Event]) -> xr.Dataset:
    """The free coupled swim of ``config`` (see ``featherstar.swim.simulate.swim``): the trajectory
    Dataset with every slot's feather root force and tip position (NaN once shed or never
    attached) and the body's acceleration s = (dv/dt, dw/dt)."""
    samples, _, stop, plan = run_free(config, opts, events)
    if stop == flexible_free.STOP_DIVERGED:
        raise SimulationDiverged(f"coupled swim of {config} diverged before t = {samples[-1, 0]:.3f} s")
    t = samples[:, flexible_free.S_TIME]
    applied, final = _applied(config, events, float(t[-1]))
    n_att = _attached_counts(t, plan.inputs.active, applied, plan)
    data = samples[:, :1 + layout.N_STATE]
    ds = trajectory_dataset(data, n_att, config, final, applied, opts, _mean_thrust(config, opts), stop,
                            plan.period / plan.steps_per_period)
    K = len(plan.slots)
    cols = samples[:, flexible_free.N_HEAD:].reshape(len(t), K, flexible_free.N_FEATHER_COLS).copy()
    attached = np.ones((len(t), K), dtype=bool)
    attached[:] = plan.inputs.active[0].astype(bool)
    starts = _event_starts(plan)
    for k, _ in enumerate(applied):
        attached[t >= starts[k] - 1e-12] = plan.inputs.active[k + 1].astype(bool)
    cols[~attached] = np.nan
    ds = ds.assign_coords(plane=["radial", "axial"],
                          feather=[f"{layer}:{slot}" for layer, slot in plan.slots])
    ds["feather"].attrs.update(units="1", long_name="slot LAYER:SLOT of the feather (1-based)")
    ds["feather_root_force"] = (("time", "feather", "plane"), cols[:, :, :2])
    ds["feather_tip_position"] = (("time", "feather", "plane"), cols[:, :, 2:])
    _plane_attrs(ds, "the feather")
    ds["body_acceleration"] = (("time", "dof"), samples[:, flexible_free.S_ACC:flexible_free.S_ACC + 6])
    ds["body_acceleration"].attrs.update(units="m s-2 (u, v, w); rad s-2 (p, q, r)",
                                         long_name="rate of the body-frame velocity: linear, angular")
    ds.attrs.update(feathers="flexible", chain_elements=plan.n, stroke_period_s=plan.period)
    return ds
