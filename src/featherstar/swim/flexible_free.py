"""Coupled free swimming: every attached feather a flexible chain riding the free body (6 DOF).

The body moves freely (position, attitude quaternion, body-frame velocity v and rate w, as
``featherstar.swim.kernel``); every attached feather k is its own chain (``featherstar.feather.chain``,
the chain ``featherstar feather`` validates), clamped at its slot's pivot p_k and flapping in its
slot's plane, spanned by the radial direction e_k (the feather at rest) and the thrust direction
n_k, with normal t_k = n_k x e_k. The chain's frame is the body's: it moves relative to the water
at v + w x p_k, accelerates at dv/dt + dw/dt x p_k + w x v + w x (w x p_k), turns at w.t_k about its
normal with the centripetal part of w x (w x r) in its plane, and sees world up as R^T z in its
own axes (the chain row's frame fields, ``featherstar.feather.layout``). Its root force (e, n) and
actuator torque (about t) act on the body at the pivot.

Out of its plane a chain is rigid: each of its bodies is a point mass at its centre there, so the
body feels -m_i a_t,i t at r_i (with the bodies' net weight along t), and the gyroscopic moment
-J_i (theta_i' + w.t) (w x t) of their rotary inertia about t. Edgewise (along t) the feather
meets the water with its thin edge: no drag or added mass there, and the in-plane drag sees only
the in-plane relative velocity. That is the model's assumption.

Joint, not split: a chain's accelerations, root force and torque are affine in its frame's
in-plane acceleration (a_e, a_n) and spin acceleration, which are linear in the body's (dv/dt,
dw/dt). So each right-hand side evaluates every chain at its known frame motion, takes its change
per unit of each of the three from the same factor (``featherstar.feather.frame_response``), and
solves the 6 x 6 system (M_b + chains' inertia) s = F for s = (dv/dt, dw/dt) exactly. M_b: the
body without its attached feathers (rigid + the body's own added mass, as ``featherstar.swim.model``
gives it for the robot with every feather shed); F: its net buoyancy, buoyancy moment, damping and
Kirchhoff terms, and the chains' loads.

A detachment stops and drops its feather's chain at the event (its momentum leaves with it); the
body's mass, buoyancy and inertia change with it, since the chain carried them. A layer switch
sets its feathers' stroke amplitude (0: commanded to their rest angle) at the event, on the
common stroke clock, through the servo model (``featherstar.swim.flexible.stage_amplitudes``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numba
import numpy as np

from featherstar.feather.chain import N_WORK, W_C, W_CX, W_CZ, W_J, W_L, W_M, W_S, W_WN, body_constants, rhs
from featherstar.feather.frame_response import frame_unit_response
from featherstar.feather.kernel import DIVERGED_RATE
from featherstar.feather.layout import (
    N_OUT, OUT_ANGLE, OUT_FX, OUT_FZ, OUT_RATE, OUT_TORQUE, P_AMP, P_CENT_XX, P_CENT_XZ, P_CENT_ZZ, P_FALL, P_FRAME_ACC,
    P_FRAME_ACC_X, P_HOLD, P_INFLOW, P_INFLOW_X, P_LE, P_M, P_MA, P_NFALL, P_NHOLD, P_NRISE, P_RISE, P_SPIN, P_SPIN_ACC,
    P_UP_X, P_UP_Z, P_WNET,
)
from featherstar.integrate.rk4 import K1, N_WORK_ROWS, make_step
from featherstar.swim.flexible import DIVERGED_SPEED, chain_rows, chain_tip, segment_of, step_at, time_of
from featherstar.swim.kernel import STOP_DIVERGED, STOP_NONE, STOP_WALL, body_kinematics, quat_to_matrix

#: Body vector: net buoyancy minus weight [N] (along world up), buoyancy m_w g [N] and its centre
#: (3,) [m], linear (6,) and quadratic (6,) damping of the body frame's velocity.
F_NET, F_BUOY, F_RB = 0, 1, 2
F_LIN, F_QUAD = 5, 11
N_FREE_BODY = 17
#: frames[k]: pivot p, radial e, normal t, thrust n (body frame).
FR_P, FR_E, FR_T, FR_N = range(4)
#: Body state: position (3,) [m], quaternion (4,), v (3,) [m/s], w (3,) [rad/s].
N_BODY_STATE = 13
#: Columns of a sample: time, the body state (13), s = (dv/dt, dw/dt) (6), then per feather: root
#: force radial, axial [N] and tip radial, axial [m] in its plane.
S_TIME = 0
S_ACC = 1 + N_BODY_STATE
N_HEAD = S_ACC + 6
N_FEATHER_COLS = 4


class FreeInputs(NamedTuple):
    """The free coupled kernel's inputs (K feathers' chains of n bodies, state size m each).

    Attributes:
        body: (N_FREE_BODY,) the body without its attached feathers (F_* fields).
        M: (6, 6) its mass matrix, rigid body and the body's own added mass [kg, kg m, kg m^2].
        frames: (K, 4, 3) each feather's pivot and axes e, t, n in the body frame.
        rows: (K, N_PARAMS) the chains' rows (their layer's), whose frame fields change as it runs.
        tables: (K, 2, TABLE_POINTS) their drag tables.
        active: (E + 1, K) 1 where feather k is attached, from the start and after each event.
        amps: (E + 1, K) its stroke amplitude [rad] then (0 while its layer is off).
        event_steps: (E,) global step at which each event applies (increasing).
        lo, hi: (3,) the body origin's bounds [m]; radius: the robot's [m].
    """

    body: np.ndarray
    M: np.ndarray
    frames: np.ndarray
    rows: np.ndarray
    tables: np.ndarray
    active: np.ndarray
    amps: np.ndarray
    event_steps: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    radius: float


@numba.njit(cache=True)
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@numba.njit(cache=True)
def _solve6(A, b, x):
    """x = A^-1 b for a (6, 6) A by Gaussian elimination with partial pivoting (A, b overwritten)."""
    for c in range(6):
        piv = c
        for r in range(c + 1, 6):
            if abs(A[r, c]) > abs(A[piv, c]):
                piv = r
        if piv != c:
            for j in range(6):
                A[c, j], A[piv, j] = A[piv, j], A[c, j]
            b[c], b[piv] = b[piv], b[c]
        for r in range(c + 1, 6):
            f = A[r, c] / A[c, c]
            for j in range(c, 6):
                A[r, j] -= f * A[c, j]
            b[r] -= f * b[c]
    for c in range(5, -1, -1):
        acc = b[c]
        for j in range(c + 1, 6):
            acc -= A[c, j] * x[j]
        x[c] = acc / A[c, c]


@numba.njit(cache=True)
def _add_point(Mt, F, G, mass, known, weight_t):
    """A point mass riding out of plane along G (6,) (its unit direction t and r x t): inertia
    mass G G^T, and the force -mass known + weight_t along G."""
    f = -mass * known + weight_t
    for a in range(6):
        F[a] += f * G[a]
        for b in range(6):
            Mt[a, b] += mass * G[a] * G[b]


@numba.njit(cache=True)
def free_rhs(seg, tloc, Y, dY, data, active, n, m, w, d, o, Mt, F, G, s, forces):
    """dY of the joint state Y (13 + K m,) at tloc [s] into stroke segment seg; s (6,) receives
    (dv/dt, dw/dt); forces (K, 2) each feather's root force (radial, axial) [N]. w (K, N_WORK, n):
    the chains' work arrays (their per-body rows filled by body_constants). Scratch: d (K, 4, m),
    o (K, 4, N_OUT), Mt (6, 6), F (6,), G (6,)."""
    body, M, frames, rows, tables = data.body, data.M, data.frames, data.rows, data.tables
    K = rows.shape[0]
    qw, qx, qy, qz = Y[3], Y[4], Y[5], Y[6]
    zb0 = 2 * (qx * qz - qw * qy)      # world up in the body frame (R's third row)
    zb1 = 2 * (qy * qz + qw * qx)
    zb2 = 1 - 2 * (qx * qx + qy * qy)
    vx, vy, vz, wx, wy, wz = Y[7], Y[8], Y[9], Y[10], Y[11], Y[12]
    # The body alone: net buoyancy, buoyancy's moment, damping, Kirchhoff terms of M.
    net = body[F_NET]
    F[0] = net * zb0
    F[1] = net * zb1
    F[2] = net * zb2
    bg = body[F_BUOY]
    F[3], F[4], F[5] = _cross(body[F_RB], body[F_RB + 1], body[F_RB + 2], bg * zb0, bg * zb1, bg * zb2)
    for a in range(6):
        nu = Y[7 + a]
        F[a] -= (body[F_LIN + a] + body[F_QUAD + a] * abs(nu)) * nu
    P = np.empty(6)
    for a in range(6):
        acc = 0.0
        for b in range(6):
            acc += M[a, b] * Y[7 + b]
            Mt[a, b] = M[a, b]
        P[a] = acc
    c0, c1, c2 = _cross(wx, wy, wz, P[0], P[1], P[2])
    F[0] -= c0
    F[1] -= c1
    F[2] -= c2
    c0, c1, c2 = _cross(vx, vy, vz, P[0], P[1], P[2])
    e0, e1, e2 = _cross(wx, wy, wz, P[3], P[4], P[5])
    F[3] -= c0 + e0
    F[4] -= c1 + e1
    F[5] -= c2 + e2
    w2 = wx * wx + wy * wy + wz * wz
    wvx, wvy, wvz = _cross(wx, wy, wz, vx, vy, vz)     # w x v: the pivots' acceleration at s = 0 ...
    Wr = np.empty((4, 6))
    coef = np.empty((3, 6))
    for k in range(K):
        if active[k] == 0.0:
            continue
        p = rows[k]
        wk = w[k]
        fr = frames[k]
        px, py, pz = fr[FR_P, 0], fr[FR_P, 1], fr[FR_P, 2]
        ex, ey, ez = fr[FR_E, 0], fr[FR_E, 1], fr[FR_E, 2]
        tx, ty, tz = fr[FR_T, 0], fr[FR_T, 1], fr[FR_T, 2]
        nx, ny, nz = fr[FR_N, 0], fr[FR_N, 1], fr[FR_N, 2]
        wpx, wpy, wpz = _cross(wx, wy, wz, px, py, pz)
        upx_, upy_, upz_ = vx + wpx, vy + wpy, vz + wpz        # the pivot's velocity
        cx_, cy_, cz_ = _cross(wx, wy, wz, wpx, wpy, wpz)
        akx, aky, akz = wvx + cx_, wvy + cy_, wvz + cz_         # ... plus w x (w x p)
        om_e = wx * ex + wy * ey + wz * ez
        om_t = wx * tx + wy * ty + wz * tz
        om_n = wx * nx + wy * ny + wz * nz
        p[P_INFLOW_X] = upx_ * ex + upy_ * ey + upz_ * ez
        p[P_INFLOW] = upx_ * nx + upy_ * ny + upz_ * nz
        p[P_SPIN] = om_t
        p[P_CENT_XX] = om_e * om_e - w2
        p[P_CENT_XZ] = om_e * om_n
        p[P_CENT_ZZ] = om_n * om_n - w2
        p[P_UP_X] = zb0 * ex + zb1 * ey + zb2 * ez
        p[P_UP_Z] = zb0 * nx + zb1 * ny + zb2 * nz
        ake = akx * ex + aky * ey + akz * ez
        akn = akx * nx + aky * ny + akz * nz
        y = Y[N_BODY_STATE + k * m:N_BODY_STATE + (k + 1) * m]
        # The known motion (u = 0), then the change per unit of a_e, a_n and the spin acceleration
        # (u = 1, 2, 3), from the same state's factor.
        p[P_FRAME_ACC_X] = ake
        p[P_FRAME_ACC] = akn
        p[P_SPIN_ACC] = 0.0
        rhs(seg, tloc, y, p, tables[k], n, d[k, 0], o[k, 0], wk, wk)
        for u in range(1, 4):
            frame_unit_response(n, wk, p, o[k, 0], u, d[k, u], o[k, u])
        # The chain's wrench on the body about its origin: force fx e + fz n at the pivot and the
        # reaction -tau t of the actuator's torque. Each unit's goes to the left side, times the
        # unit's coefficients in s: a_e = e.dv/dt + (p x e).dw/dt + ..., spin_acc = t.dw/dt.
        for u in range(4):
            fx, fz, tau = o[k, u, OUT_FX], o[k, u, OUT_FZ], o[k, u, OUT_TORQUE]
            f0 = fx * ex + fz * nx
            f1 = fx * ey + fz * ny
            f2 = fx * ez + fz * nz
            m0, m1, m2 = _cross(px, py, pz, f0, f1, f2)
            Wr[u, 0], Wr[u, 1], Wr[u, 2] = f0, f1, f2
            Wr[u, 3], Wr[u, 4], Wr[u, 5] = m0 - tau * tx, m1 - tau * ty, m2 - tau * tz
        _unit_coefficients(fr, coef)
        for a in range(6):
            F[a] += Wr[0, a]
            for u in range(3):
                for b in range(6):
                    Mt[a, b] -= Wr[u + 1, a] * coef[u, b]
        # Out of the plane: the chain's bodies as point masses, root half-element first.
        phi, phid = o[k, 0, OUT_ANGLE], o[k, 0, OUT_RATE]
        ake_t = akx * tx + aky * ty + akz * tz
        weight_t = zb0 * tx + zb1 * ty + zb2 * tz
        le = p[P_LE]
        lr = 0.5 * le
        cph, sph = math.cos(phi), math.sin(phi)
        mass, wnet = 0.5 * p[P_M], 0.5 * p[P_WNET]
        gyro = (mass + 0.5 * p[P_MA]) * lr * lr / 12.0 * (phid + om_t)   # sum of J_i (theta_i' + w.t)
        xi, zi = 0.5 * lr * cph, -0.5 * lr * sph
        xd, zd = -0.5 * lr * phid * sph, -0.5 * lr * phid * cph
        vax, vaz = -lr * phid * sph, -lr * phid * cph                    # the next pin's velocity
        for i in range(-1, n):
            if i >= 0:
                xi, zi = wk[W_CX, i], wk[W_CZ, i]
                mass, wnet = wk[W_M, i], wk[W_WN, i]
                om_i = y[n + i]
                li = wk[W_L, i]
                xd = vax - 0.5 * li * om_i * wk[W_S, i]
                zd = vaz - 0.5 * li * om_i * wk[W_C, i]
                vax -= li * om_i * wk[W_S, i]
                vaz -= li * om_i * wk[W_C, i]
                gyro += wk[W_J, i] * (om_i + om_t)
            rx, ry, rz = px + xi * ex + zi * nx, py + xi * ey + zi * ny, pz + xi * ez + zi * nz
            G[0], G[1], G[2] = tx, ty, tz
            G[3], G[4], G[5] = _cross(rx, ry, rz, tx, ty, tz)
            known = ake_t + 2.0 * (om_n * xd - om_e * zd) + om_t * (om_e * xi + om_n * zi)
            _add_point(Mt, F, G, mass, known, -wnet * weight_t)
        gx_, gy_, gz_ = _cross(wx, wy, wz, tx, ty, tz)
        F[3] -= gyro * gx_
        F[4] -= gyro * gy_
        F[5] -= gyro * gz_
    rhs_b = F.copy()
    _solve6(Mt, rhs_b, s)
    body_kinematics(Y, dY)
    for a in range(6):
        dY[7 + a] = s[a]
    for k in range(K):
        base = N_BODY_STATE + k * m
        if active[k] == 0.0:
            for i in range(m):
                dY[base + i] = 0.0
            forces[k, 0] = 0.0
            forces[k, 1] = 0.0
            continue
        _unit_coefficients(frames[k], coef)
        c1 = 0.0
        c2 = 0.0
        c3 = 0.0
        for b in range(6):
            c1 += coef[0, b] * s[b]
            c2 += coef[1, b] * s[b]
            c3 += coef[2, b] * s[b]
        for i in range(m):
            dY[base + i] = d[k, 0, i] + c1 * d[k, 1, i] + c2 * d[k, 2, i] + c3 * d[k, 3, i]
        for j, col in ((0, OUT_FX), (1, OUT_FZ)):
            forces[k, j] = o[k, 0, col] + c1 * o[k, 1, col] + c2 * o[k, 2, col] + c3 * o[k, 3, col]


@numba.njit(cache=True)
def _unit_coefficients(fr, coef):
    """coef (3, 6): a feather's frame accelerations a_e, a_n and spin_acc as linear forms in
    s = (dv/dt, dw/dt): [e, p x e], [n, p x n], [0, t]."""
    px, py, pz = fr[FR_P, 0], fr[FR_P, 1], fr[FR_P, 2]
    for u, ax in ((0, FR_E), (1, FR_N)):
        g0, g1, g2 = fr[ax, 0], fr[ax, 1], fr[ax, 2]
        h0, h1, h2 = _cross(px, py, pz, g0, g1, g2)
        coef[u, 0], coef[u, 1], coef[u, 2] = g0, g1, g2
        coef[u, 3], coef[u, 4], coef[u, 5] = h0, h1, h2
    coef[2, 0], coef[2, 1], coef[2, 2] = 0.0, 0.0, 0.0
    coef[2, 3], coef[2, 4], coef[2, 5] = fr[FR_T, 0], fr[FR_T, 1], fr[FR_T, 2]


@numba.njit(cache=True)
def _derivative(t, Y, dY, args):
    seg, data, active, n, m, w, d, o, Mt, F, G, s, forces = args
    free_rhs(seg, t, Y, dY, data, active, n, m, w, d, o, Mt, F, G, s, forces)


_step = make_step(_derivative)


@numba.njit(cache=True)
def integrate_free(Y0, n, m, data, total_steps, sample_every):
    """Run the free coupled swim for ``total_steps`` steps of the chains' segment plan (rows[0]'s
    step counts and durations, shared by every feather); sample every ``sample_every`` steps.

    Returns (samples (k, N_HEAD + N_FEATHER_COLS K), final Y, stop flag): STOP_WALL at the tank's
    bounds, STOP_DIVERGED when the state is not finite or beyond the divergence bounds.
    """
    rows = data.rows
    K = rows.shape[0]
    p0 = rows[0]
    seg_steps = (int(p0[P_NRISE]), int(p0[P_NHOLD]), int(p0[P_NFALL]), int(p0[P_NHOLD]))
    seg_time = (p0[P_RISE], p0[P_HOLD], p0[P_FALL], p0[P_HOLD])
    period = seg_time[0] + seg_time[1] + seg_time[2] + seg_time[3]
    out = np.zeros((total_steps // sample_every + 2, N_HEAD + N_FEATHER_COLS * K))
    Y = Y0.copy()
    k = np.empty((N_WORK_ROWS, Y.shape[0]))
    w = np.empty((K, N_WORK, n))
    for j in range(K):
        body_constants(rows[j], n, w[j])
    d = np.zeros((K, 4, m))
    o = np.zeros((K, 4, N_OUT))
    Mt = np.zeros((6, 6))
    F = np.zeros(6)
    G = np.zeros(6)
    s = np.zeros(6)
    s_scratch = np.zeros(6)
    forces = np.zeros((K, 2))
    scratch = np.zeros((K, 2))
    ev = 0
    active = data.active[0]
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
                    active = data.active[ev]
                    rows[:, P_AMP] = data.amps[ev]
                tloc = jstep * h
                free_rhs(seg, tloc, Y, k[K1], data, active, n, m, w, d, o, Mt, F, G, s, forces)
                if step % sample_every == 0:
                    _sample(out, kout, cycle * period + seg_start + tloc, Y, s, forces, o, rows, n, m, w)
                    kout += 1
                args = (seg, data, active, n, m, w, d, o, Mt, F, G, s_scratch, scratch)
                if not _step(tloc, h, Y, k, args) or not _bounded(Y, K, n, m):
                    flag = STOP_DIVERGED
                else:
                    qn = math.sqrt(Y[3] ** 2 + Y[4] ** 2 + Y[5] ** 2 + Y[6] ** 2)
                    for a in range(3, 7):
                        Y[a] /= qn
                    for a in range(3):
                        if Y[a] - data.radius < data.lo[a] or Y[a] + data.radius > data.hi[a]:
                            flag = STOP_WALL
                step += 1
            seg_start += seg_time[seg]
        cycle += 1
    t_end = time_of(step, seg_steps, seg_time, period)
    seg, tloc = segment_of(step, seg_steps, seg_time)
    if flag != STOP_DIVERGED:
        free_rhs(seg, tloc, Y, k[K1], data, active, n, m, w, d, o, Mt, F, G, s, forces)
        _sample(out, kout, t_end, Y, s, forces, o, rows, n, m, w)
        kout += 1
    return out[:kout], Y, flag


@numba.njit(cache=True)
def _bounded(Y, K, n, m):
    """Whether the body's speed and every chain's rates are finite and below the divergence bounds."""
    for a in range(7, 10):
        if not abs(Y[a]) < DIVERGED_SPEED:
            return False
    for j in range(K):
        for i in range(n):
            if not abs(Y[N_BODY_STATE + j * m + n + i]) < DIVERGED_RATE:
                return False
    return True


@numba.njit(cache=True)
def _sample(out, kout, t, Y, s, forces, o, rows, n, m, w):
    out[kout, S_TIME] = t
    out[kout, 1:1 + N_BODY_STATE] = Y[:N_BODY_STATE]
    out[kout, S_ACC:S_ACC + 6] = s
    for j in range(rows.shape[0]):
        c = N_HEAD + N_FEATHER_COLS * j
        out[kout, c] = forces[j, 0]
        out[kout, c + 1] = forces[j, 1]
        y = Y[N_BODY_STATE + j * m:N_BODY_STATE + (j + 1) * m]
        tx, tz = chain_tip(y, o[j, 0, OUT_ANGLE], rows[j, P_LE], n, w[j])
        out[kout, c + 2] = tx
        out[kout, c + 3] = tz


@dataclasses.dataclass(frozen=True)
class FreePlan:
    """A free coupled run's inputs and timing (``plan_free``).

    Attributes:
        inputs: the kernel's FreeInputs; y0: (13 + K m,) start state; n, m: chain bodies and
        chain state size; period: stroke period [s]; steps_per_period: whole steps per period;
        slots: (K,) (layer, slot) numbers of the chains, the robot's flat slot order.
    """

    inputs: FreeInputs
    y0: np.ndarray
    n: int
    m: int
    period: float
    steps_per_period: int
    slots: tuple


def feather_frames(config) -> np.ndarray:
    """(K, 4, 3) pivot, radial e, normal t = n x e and thrust n of every slot (flat order)."""
    from featherstar.swim.model import _radial

    out = []
    for _, _, slot in config.robot.flat_slots:
        n = np.asarray(slot.direction, dtype=float)
        e = _radial(slot)
        if not np.linalg.norm(e) > 0:
            raise ValueError(f"the flexible feather model needs each slot off its thrust axis (a radial direction), "
                             f"got position {list(slot.position)} along direction {list(n)}")
        out.append((np.asarray(slot.position, dtype=float), e, np.cross(n, e), n))
    return np.array(out)


def body_inputs(config, opts) -> tuple[np.ndarray, np.ndarray]:
    """(body vector (N_FREE_BODY,), M (6, 6)) of the body without any feather: the robot's mass
    properties with every slot shed (``featherstar.swim.model``), its added mass and damping."""
    from featherstar import constants
    from featherstar.robot.configuration import Configuration
    from featherstar.swim.model import FeatherArrays, mass_properties

    bare = Configuration(config.robot, (False,) * len(config.attached))
    z = np.zeros((0, 3))
    mp = mass_properties(bare, FeatherArrays(z, z, z, z, np.zeros(0), np.zeros(0), np.zeros(0),
                                             np.zeros(0, dtype=np.int64)))
    g = constants.GRAVITY
    body = config.robot.body
    vec = np.zeros(N_FREE_BODY)
    vec[F_NET] = (mp.displaced_water_mass - mp.mass) * g
    vec[F_BUOY] = mp.displaced_water_mass * g
    vec[F_RB:F_RB + 3] = mp.buoyancy_centre
    vec[F_LIN:F_LIN + 6] = opts.body_drag_scale * np.asarray(body.linear_damping, dtype=float)
    vec[F_QUAD:F_QUAD + 6] = opts.body_drag_scale * np.asarray(body.quadratic_damping, dtype=float)
    return vec, np.ascontiguousarray(mp.M)


def plan_free(config, opts, events, lo, hi, radius: float, p0, q0) -> FreePlan:
    """The free coupled run's inputs for ``config`` under ``opts`` (SwimOptions), detachment
    ``events`` (validated), the body origin's bounds lo, hi (3,) [m], robot radius [m], start
    position p0 (3,) [m] and attitude q0 (4,)."""
    from featherstar.feather.layout import state_size
    from featherstar.swim.flexible import check_timing, shared_steps, stage_amplitudes

    check_timing(config)
    frames = feather_frames(config)
    flat = config.robot.flat_slots
    R0 = quat_to_matrix(np.asarray(q0, dtype=float))
    up = frames[:, FR_N] @ R0[2]                    # each slot's thrust axis . world up at the start
    up_axial: list[list[float]] = [[] for _ in config.robot.layers]
    for (j, _, _), u in zip(flat, up):
        up_axial[j].append(float(u))
    layer_rows, layer_tables, layer_states = chain_rows(config, opts, 1.0, up_axial)
    n = int(round(config.robot.layers[0].feather_length / layer_rows[0][0]))
    m = state_size(n, opts.servo)
    per, period = shared_steps(layer_rows, opts.dt)
    rows = np.array([layer_rows[j] for j, _, _ in flat])
    tables = np.array([layer_tables[j] for j, _, _ in flat])
    taken = [0] * len(config.robot.layers)
    states = []
    for j, _, _ in flat:
        states.append(layer_states[j][taken[j]])
        taken[j] += 1
    body, M = body_inputs(config, opts)
    layer_amps, sheds = stage_amplitudes(config, opts, events, layer_rows[:, P_AMP].copy())
    layer_of = [j for j, _, _ in flat]
    amps = layer_amps[:, layer_of]
    active = [np.asarray(config.attached, dtype=float)]
    steps = []
    cur = config
    for e, shed in zip(events, sheds):
        cur = cur.shed(shed)
        active.append(np.asarray(cur.attached, dtype=float))
        steps.append(step_at(e.time, per, period, rows[0]))
    y0 = np.concatenate([np.asarray(p0, dtype=float), np.asarray(q0, dtype=float), np.zeros(6), *states])
    inputs = FreeInputs(body=body, M=M, frames=np.ascontiguousarray(frames),
                        rows=np.ascontiguousarray(rows), tables=np.ascontiguousarray(tables),
                        active=np.ascontiguousarray(active), amps=np.ascontiguousarray(amps),
                        event_steps=np.array(steps, dtype=np.int64),
                        lo=np.asarray(lo, dtype=float), hi=np.asarray(hi, dtype=float), radius=float(radius))
    return FreePlan(inputs, y0, n, m, period, per, tuple(config.robot.slot_numbers))
