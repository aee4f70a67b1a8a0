"""Coupled swimming on the rod: every feather a flexible chain riding the body (``--feathers flexible``).

On the rod the body has one degree of freedom, its displacement x [m] along its thrust axis n
(the rod is vertical and the thrust axis lies along it: start ``down`` or ``up``), and every
feather of a layer moves alike (same stroke, root moving with the body along its own normal n).
So each layer is one chain (``featherstar.feather.chain``, the chain ``featherstar feather``
validates) standing for its K_j attached feathers. The chain's root frame moves with the body at
velocity V and acceleration A along n: its loads see the water streaming at -V (the chain's
``inflow``, U = V) and every body of it accelerates by A more (``frame_acceleration``). The root
force of each chain acts on the body. Body and chains are integrated together, one state
[x, V, chain_1, ..., chain_L], by fixed-step RK4 on the chains' planned steps (whole steps per
stroke segment, as ``featherstar feather`` does).

The joint solution is exact, not split: a chain's accelerations and root force are affine in A,
so each right-hand side evaluates every chain at A = 0, takes its change per unit of A from the
same factor (``featherstar.feather.frame_response``), and solves the body's
(m_b + m_a,b) A = F_b(V) + sum_j K_j f_j(A) for A, the chains' inertia included. m_b, m_a,b,
F_b: the body without its attached feathers (their plastic, displaced water and added mass are
the chains'): net buoyancy along n, linear and quadratic damping of the body's heave.

Gravity in the chain's frame: the chain's net weight acts along -n on a rig (thrust up); riding a
body whose thrust axis points down it acts along +n (``gravity`` of the chain's options times
n . z_world). A detachment removes a feather of its layer at the event (its momentum leaves with
it: the body's velocity does not jump). A layer off from the start holds its feathers at their
rest angle (the root's stroke amplitude 0).
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numba
import numpy as np

from featherstar import constants
from featherstar.feather.chain import N_WORK, W_L, body_constants, rhs
from featherstar.feather.frame_response import UNIT_Z, frame_unit_response
from featherstar.feather.kernel import DIVERGED_RATE
from featherstar.feather.layout import (
    N_OUT, OUT_ANGLE, OUT_FX, OUT_FZ, P_AMP, P_FALL, P_FRAME_ACC, P_HOLD, P_INFLOW, P_LE, P_NFALL, P_NHOLD, P_NRISE,
    P_RISE,
)
from featherstar.integrate.rk4 import K1, N_WORK_ROWS, make_step
from featherstar.swim.kernel import STOP_DIVERGED, STOP_FLOOR, STOP_NONE, STOP_WALL
from featherstar.swim.start import STARTS

#: Body vector of the coupled rod (RodBody's fields).
R_MASS, R_FORCE, R_LINEAR, R_QUADRATIC, R_HELD, R_AXIS, R_Z0, R_LO, R_HI, R_RADIUS = range(10)
N_ROD_BODY = 10
#: Body modes: free on the rod, held (infinite mass, V stays at its start: 0 held, U towed).
ROD_FREE, ROD_HELD = 0, 1

#: Columns of a sample row before the per-layer blocks: time, x, V, A.
S_TIME, S_X, S_V, S_A = range(4)
#: Per-layer columns (one feather of the layer): root force radial, axial [N], tip radial, axial [m].
L_FX, L_FZ, L_TIPX, L_TIPZ = range(4)
N_LAYER_COLS = 4
N_HEAD = 4
#: Body speed [m/s] beyond which a run is declared diverged (the chains' bound: the feather
#: kernel's DIVERGED_RATE [rad/s]).
DIVERGED_SPEED = 100.0


class RodInputs(NamedTuple):
    """The coupled rod's kernel inputs (L layers, chains of n bodies, state size m per chain).

    Attributes:
        body: (N_ROD_BODY,) [m_b + m_a,b [kg], net buoyancy along n [N], linear [kg/s] and
            quadratic [kg/m] heave damping, ROD_FREE or ROD_HELD, n . z_world (+1 or -1), start
            height z0 [m], lowest and highest z of the body origin [m], robot radius [m]].
        rows: (L, N_PARAMS) the chains' parameter rows (``featherstar.feather.layout``), changed
            in place (inflow, frame acceleration) while it runs.
        tables: (L, 2, TABLE_POINTS) their drag tables.
        counts: (E + 1, L) attached feathers per layer from the start and after each event.
        amps: (E + 1, L) each layer's stroke amplitude [rad] from the start and after each event.
        event_steps: (E,) int64 global step index at which each event applies (increasing).
    """

    body: np.ndarray
    rows: np.ndarray
    tables: np.ndarray
    counts: np.ndarray
    amps: np.ndarray
    event_steps: np.ndarray


@numba.njit(cache=True)
def chain_tip(y, phi, p_le, n, w):
    """Tip of a chain in its frame (radial, axial) [m] for angles y[:n] and root angle phi."""
    x = 0.5 * p_le * math.cos(phi)
    z = -0.5 * p_le * math.sin(phi)
    for i in range(n):
        x += w[W_L, i] * math.cos(y[i])
        z -= w[W_L, i] * math.sin(y[i])
    return x, z


@numba.njit(cache=True)
def rod_rhs(seg, tloc, Y, dY, data, counts, n, m, w, wm, d0, d1, o0, o1, forces):
    """dY of the joint state Y (2 + L m,) at tloc [s] into stroke segment seg; forces (L, 2)
    receives each layer's root force (radial, axial) [N] per feather. Returns A [m/s^2]."""
    body, rows, tables = data.body, data.rows, data.tables
    L = rows.shape[0]
    V = Y[1]
    held = body[R_HELD] == ROD_HELD
    F = body[R_FORCE] - (body[R_LINEAR] + body[R_QUADRATIC] * abs(V)) * V
    meff = body[R_MASS]
    for j in range(L):
        p = rows[j]
        p[P_INFLOW] = V
        y = Y[2 + j * m:2 + (j + 1) * m]
        p[P_FRAME_ACC] = 0.0
        rhs(seg, tloc, y, p, tables[j], n, d0[j], o0[j], w[j], wm)
        if not held:
            # the change per unit of A, from the same state's factor
            frame_unit_response(n, w[j], p, o0[j], UNIT_Z, d1[j], o1[j])
            F += counts[j] * o0[j, OUT_FZ]
            meff -= counts[j] * o1[j, OUT_FZ]
    A = 0.0 if held else F / meff
    dY[0] = V
    dY[1] = A
    for j in range(L):
        base = 2 + j * m
        for i in range(m):
            dY[base + i] = d0[j, i] + A * d1[j, i] if not held else d0[j, i]
        if held:
            forces[j, 0] = o0[j, OUT_FX]
            forces[j, 1] = o0[j, OUT_FZ]
        else:
            forces[j, 0] = o0[j, OUT_FX] + A * o1[j, OUT_FX]
            forces[j, 1] = o0[j, OUT_FZ] + A * o1[j, OUT_FZ]
    return A


@numba.njit(cache=True)
def _derivative(t, Y, dY, args):
    seg, data, counts, n, m, w, wm, d0, d1, o0, o1, forces = args
    rod_rhs(seg, t, Y, dY, data, counts, n, m, w, wm, d0, d1, o0, o1, forces)


_step = make_step(_derivative)


@numba.njit(cache=True)
def integrate_rod(Y0, n, m, data, total_steps, sample_every):
    """Run the coupled rod for ``total_steps`` steps of the chains' segment plan (rows[0]'s
    step counts and durations: every layer shares the stroke's timing); sample every
    ``sample_every`` steps.

    Returns (samples (k, N_HEAD + N_LAYER_COLS L), final Y, stop flag). Stops at the floor or
    the top (STOP_FLOOR / STOP_WALL) or when the state is not finite (STOP_DIVERGED).
    """
    body, rows = data.body, data.rows
    L = rows.shape[0]
    p0 = rows[0]
    seg_steps = (int(p0[P_NRISE]), int(p0[P_NHOLD]), int(p0[P_NFALL]), int(p0[P_NHOLD]))
    seg_time = (p0[P_RISE], p0[P_HOLD], p0[P_FALL], p0[P_HOLD])
    period = seg_time[0] + seg_time[1] + seg_time[2] + seg_time[3]
    nout = total_steps // sample_every + 2
    out = np.zeros((nout, N_HEAD + N_LAYER_COLS * L))
    Y = Y0.copy()
    nY = Y.shape[0]
    k = np.empty((N_WORK_ROWS, nY))
    w = np.empty((L, N_WORK, n))
    for j in range(L):
        body_constants(rows[j], n, w[j])
    wm = np.empty((n, n))
    d0 = np.zeros((L, m))
    d1 = np.zeros((L, m))
    o0 = np.zeros((L, N_OUT))
    o1 = np.zeros((L, N_OUT))
    forces = np.zeros((L, 2))
    scratch = np.zeros((L, 2))
    ev = 0
    counts = data.counts[0]
    rows[:, P_AMP] = data.amps[0]
    step = 0
    kout = 0
    flag = STOP_NONE
    cycle = 0
    while step < total_steps and flag == STOP_NONE:
        seg_start = 0.0
        for seg in range(4):
            ns = seg_steps[seg]
            if ns == 0:
                continue
            h = seg_time[seg] / ns
            for jstep in range(ns):
                if step >= total_steps or flag != STOP_NONE:
                    break
                while ev < data.event_steps.shape[0] and data.event_steps[ev] <= step:
                    ev += 1
                    counts = data.counts[ev]
                    rows[:, P_AMP] = data.amps[ev]
                tloc = jstep * h
                A = rod_rhs(seg, tloc, Y, k[K1], data, counts, n, m, w, wm, d0, d1, o0, o1, forces)
                if step % sample_every == 0:
                    _sample(out, kout, cycle * period + seg_start + tloc, Y, A, forces, o0, rows, n, m, w)
                    kout += 1
                args = (seg, data, counts, n, m, w, wm, d0, d1, o0, o1, scratch)
                if not _step(tloc, h, Y, k, args) or not _bounded(Y, L, n, m):
                    flag = STOP_DIVERGED
                else:
                    z = body[R_Z0] + body[R_AXIS] * Y[0]
                    if z - body[R_RADIUS] < body[R_LO]:
                        flag = STOP_FLOOR
                    elif z + body[R_RADIUS] > body[R_HI]:
                        flag = STOP_WALL
                step += 1
            seg_start += seg_time[seg]
        cycle += 1
    # the final state, at the time the last step ended
    t_end = time_of(step, seg_steps, seg_time, period)
    seg, tloc = segment_of(step, seg_steps, seg_time)
    if flag != STOP_DIVERGED:
        A = rod_rhs(seg, tloc, Y, k[K1], data, counts, n, m, w, wm, d0, d1, o0, o1, forces)
        _sample(out, kout, t_end, Y, A, forces, o0, rows, n, m, w)
        kout += 1
    return out[:kout], Y, flag


@numba.njit(cache=True)
def _bounded(Y, L, n, m):
    """Whether the body's speed and every chain's rates are finite and below the divergence bounds
    (written so that NaN fails them)."""
    if not abs(Y[1]) < DIVERGED_SPEED:
        return False
    for j in range(L):
        for i in range(n):
            if not abs(Y[2 + j * m + n + i]) < DIVERGED_RATE:
                return False
    return True


@numba.njit(cache=True)
def _sample(out, kout, t, Y, A, forces, o, rows, n, m, w):
    out[kout, S_TIME] = t
    out[kout, S_X] = Y[0]
    out[kout, S_V] = Y[1]
    out[kout, S_A] = A
    for j in range(rows.shape[0]):
        c = N_HEAD + N_LAYER_COLS * j
        out[kout, c + L_FX] = forces[j, 0]
        out[kout, c + L_FZ] = forces[j, 1]
        tx, tz = chain_tip(Y[2 + j * m:2 + (j + 1) * m], o[j, OUT_ANGLE], rows[j, P_LE], n, w[j])
        out[kout, c + L_TIPX] = tx
        out[kout, c + L_TIPZ] = tz


@numba.njit(cache=True)
def time_of(step, seg_steps, seg_time, period):
    """Start time [s] of global step ``step``."""
    per = seg_steps[0] + seg_steps[1] + seg_steps[2] + seg_steps[3]
    c = step // per
    r = step - c * per
    t = c * period
    for s in range(4):
        if r < seg_steps[s]:
            return t + r * seg_time[s] / seg_steps[s]
        r -= seg_steps[s]
        t += seg_time[s]
    return t


@numba.njit(cache=True)
def segment_of(step, seg_steps, seg_time):
    per = seg_steps[0] + seg_steps[1] + seg_steps[2] + seg_steps[3]
    r = step % per
    for s in range(4):
        if r < seg_steps[s]:
            return s, r * seg_time[s] / seg_steps[s]
        r -= seg_steps[s]
    return 0, 0.0


@dataclasses.dataclass(frozen=True)
class RodPlan:
    """A coupled rod run's inputs and timing (``plan_rod``).

    Attributes:
        inputs: the kernel's RodInputs.
        y0: (2 + L m,) start state.
        n, m: chain bodies and chain state size.
        period: stroke period [s]; steps_per_period: whole steps per period.
    """

    inputs: RodInputs
    y0: np.ndarray
    n: int
    m: int
    period: float
    steps_per_period: int


def chain_rows(config, opts, sign: float, up_axial=None):
    """Each layer's chain row, drag table and start state, as ``featherstar feather`` plans it
    (RK4), in the body's gravity (``sign`` = n . z_world) with the swim's drag scale.
    ``up_axial``: (L,) list of per-chain world-up components along the thrust axis, one start
    state per entry of ``up_axial[j]`` for layer j (the free model's slots); then ``states[j]``
    is that list. At the rest angle a chain lies along its radial axis, so only gravity's axial
    component bends it: its static equilibrium under that component is the rest state."""
    from featherstar.feather import plan as feather_plan
    from featherstar.feather.simulate import kernel_inputs
    from featherstar.feather.statics import equilibrium_angles
    from featherstar.feather import layout as flayout
    from featherstar.swim.thrust import feather_inputs

    rows, tables, states = [], [], []
    for j, layer in enumerate(config.robot.layers):
        feather, fopts, _ = feather_inputs(layer.feather_width, layer.feather_length, layer.stroke, opts.servo,
                                           opts.servo_speed_scale, opts.model, samples_per_cycle=4)
        feather = dataclasses.replace(feather, drag_scale=opts.feather_drag_scale, elements=opts.elements)
        fopts = dataclasses.replace(fopts, integrator="rk4", gravity=sign * fopts.gravity)
        stroke = layer.stroke
        plan = feather_plan.plan_design(feather, layer.stroke, fopts)
        p, table = kernel_inputs(feather, stroke, fopts, plan)
        rows.append(p)
        tables.append(table)

        def rest(g):
            state = np.zeros(flayout.state_size(feather.elements, fopts.servo is not None))
            state[:feather.elements] = equilibrium_angles(feather, fopts.medium, 0.0, g)
            return state

        states.append(rest(fopts.gravity) if up_axial is None else [rest(u * fopts.gravity) for u in up_axial[j]])
    return np.array(rows), np.array(tables), states


def stage_amplitudes(config, opts, events, amplitude: np.ndarray) -> tuple[np.ndarray, list]:
    """((E + 1, L) each layer's stroke amplitude [rad] from the start and after each event, the
    detachment pairs of each event (empty for a switch)): a layer off (``opts.layers_on``, or a
    ``layer_off`` event) has amplitude 0, its feathers commanded to their rest angle as the
    firmware sends the servo to neutral; ``layer_on`` gives it back its stroke, which runs on the
    common stroke clock (the firmware's layer joins the running stroke time). A switch mid-run
    needs the servo model: an exact root would jump to the new angle in no time."""
    on = _layers_on(config, opts)
    stages = [np.where(on, amplitude, 0.0)]
    sheds: list = []
    for e in events:
        if e.kind == "detach":
            sheds.append([(e.layer, e.slot)])
            stages.append(stages[-1].copy())
            continue
        if not opts.servo:
            raise ValueError(f"a layer switch in the flexible feather model ({e.kind} of layer {e.layer} at "
                             f"{e.time:g} s) needs the servo model (--servo): the exact root would jump to the new "
                             f"angle in no time")
        a = stages[-1].copy()
        j = config.robot.layer_position(e.layer)
        a[j] = amplitude[j] if e.kind == "layer_on" else 0.0
        stages.append(a)
        sheds.append([])
    return np.array(stages), sheds


def _layers_on(config, opts) -> np.ndarray:
    robot = config.robot
    on = np.ones(robot.n_layers, dtype=bool)
    if opts.layers_on is not None:
        on[:] = False
        on[[robot.layer_position(j) for j in opts.layers_on]] = True
    return on


def body_alone(config) -> tuple[float, float]:
    """(mass, displaced water mass) [kg] of the body without its attached feathers."""
    from featherstar.swim.model import feather_mass, mass_properties

    mp = mass_properties(config)
    m, mw = mp.mass, mp.displaced_water_mass
    for (_, layer, _), attached in zip(config.robot.flat_slots, config.attached):
        if attached:
            m -= feather_mass(layer)
            mw -= constants.WATER_DENSITY * layer.feather_width * layer.feather_length * constants.FEATHER_THICKNESS
    return m, mw


def layer_counts(config) -> np.ndarray:
    """(L,) attached feathers per layer."""
    counts = np.zeros(config.robot.n_layers)
    for (j, _, _), attached in zip(config.robot.flat_slots, config.attached):
        counts[j] += bool(attached)
    return counts


def shared_steps(rows: np.ndarray, dt: float | None) -> tuple[int, float]:
    """Put every chain row (L, N_PARAMS) on the steps of the finest (all share the stroke's timing),
    and at most ``dt`` [s] long when given; returns (steps per period, period [s])."""
    for c in (P_NRISE, P_NHOLD, P_NFALL):
        rows[:, c] = rows[:, c].max()
    if dt is not None:
        for c, d in ((P_NRISE, P_RISE), (P_NHOLD, P_HOLD), (P_NFALL, P_FALL)):
            if rows[0, d] > 0:
                rows[:, c] = np.maximum(rows[:, c], math.ceil(rows[0, d] / dt))
    per = int(rows[0, P_NRISE] + 2 * rows[0, P_NHOLD] + rows[0, P_NFALL])
    return per, float(rows[0, P_RISE] + 2 * rows[0, P_HOLD] + rows[0, P_FALL])


def check_timing(config) -> None:
    """ValueError unless every layer's stroke has the same timing (the chains share their steps)."""
    timing = {(l.stroke.rise, l.stroke.fall, l.stroke.hold) for l in config.robot.layers}
    if len(timing) > 1:
        raise ValueError(f"the flexible feather model needs every layer's stroke on the same timing (rise, fall, "
                         f"hold), got {sorted(timing)} s")


def check_rod_robot(config, opts) -> float:
    """n . z_world of a robot that can ride the rod with flexible feathers; ValueError naming
    what is not so."""
    start = opts.start or "down"          # SwimOptions checked the mode, start and thrust source
    for layer in config.robot.layers:
        for slot in layer.slots:
            if not np.allclose(slot.direction, (0.0, 0.0, 1.0), atol=1e-12):
                raise ValueError(f"the flexible feather model on the rod needs every slot's thrust along the body's "
                                 f"z axis, got {list(slot.direction)} in layer {layer}")
    check_timing(config)
    w, x, y, z = STARTS[start]
    return float(1 - 2 * (x * x + y * y))        # the thrust axis's world z


def plan_rod(config, opts, events, bounds: tuple[float, float], radius: float, z0: float,
             held_speed: float | None = None) -> RodPlan:
    """The coupled rod's inputs for ``config`` under ``opts`` (SwimOptions), detachment ``events``
    (validated), the body origin's z bounds [m], robot radius [m] and start height z0 [m];
    ``held_speed``: hold the body at this speed along n [m/s] (0: held, else towed) instead of
    letting it move."""
    from featherstar.feather.layout import state_size

    sign = check_rod_robot(config, opts)
    rows, tables, states = chain_rows(config, opts, sign)
    n = int(round(config.robot.layers[0].feather_length / rows[0][0]))
    m = state_size(n, opts.servo)
    per, period = shared_steps(rows, opts.dt)
    m_b, mw_b = body_alone(config)
    body = config.robot.body
    scale = opts.body_drag_scale
    vec = np.zeros(N_ROD_BODY)
    vec[R_MASS] = m_b + body.added_mass[2]
    vec[R_FORCE] = sign * (mw_b - m_b) * constants.GRAVITY
    vec[R_LINEAR] = scale * body.linear_damping[2]
    vec[R_QUADRATIC] = scale * body.quadratic_damping[2]
    vec[R_HELD] = ROD_FREE if held_speed is None else ROD_HELD
    vec[R_AXIS] = sign
    vec[R_Z0], vec[R_LO], vec[R_HI], vec[R_RADIUS] = z0, bounds[0], bounds[1], radius
    amps, sheds = stage_amplitudes(config, opts, events, rows[:, P_AMP].copy())
    counts = [layer_counts(config)]
    steps = []
    cur = config
    for e, shed in zip(events, sheds):
        cur = cur.shed(shed)
        counts.append(layer_counts(cur))
        steps.append(step_at(e.time, per, period, rows[0]))
    y0 = np.concatenate([[0.0, held_speed or 0.0], *states])
    inputs = RodInputs(body=vec, rows=np.ascontiguousarray(rows), tables=np.ascontiguousarray(tables),
                       counts=np.ascontiguousarray(counts, dtype=float), amps=np.ascontiguousarray(amps),
                       event_steps=np.array(steps, dtype=np.int64))
    return RodPlan(inputs, y0, n, m, period, per)


def step_at(t: float, per: int, period: float, row) -> int:
    """The global step index whose start is nearest time t [s]."""
    times: list[float] = []
    acc = 0.0
    for c, d in ((P_NRISE, P_RISE), (P_NHOLD, P_HOLD), (P_NFALL, P_FALL), (P_NHOLD, P_HOLD)):
        ns = int(row[c])
        times.extend(acc + i * row[d] / ns for i in range(ns))
        acc += row[d]
    cycle = int(t // period)
    i = int(np.argmin(np.abs(np.array(times + [period]) - (t - cycle * period))))
    return cycle * per + i
