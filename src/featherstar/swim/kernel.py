"""Compiled right-hand side of the swimming robot and its fixed-step RK4 run.

State y (13,) and inputs: ``featherstar.swim.layout`` (``SwimInputs``, the body vector, the mode
codes). Rod mode (MODE_ROD) uses the same state with the attitude frozen and the velocity
constrained to the rod (world z). Steps: ``featherstar.integrate.rk4``. body_force and rhs_into
are inlined where they are called: the inputs' arrays then cost no reference counting per call
(called as functions, the run was 28 % slower than with positional arrays).

Forces, body frame: weight m g at the centre of gravity (origin), buoyancy m_w g at r_b, body
damping (linear + quadratic, diagonal), Kirchhoff/Coriolis terms of the full 6 x 6 mass matrix
(rigid body + body added mass + each attached feather's added mass), and for each attached
feather k at r_k: its thrust T(t) along n_k plus (resolved mode) its radial root force along
e_k at its root, and drag -(c_k |v_n| + l_k) v_n n_k on the normal velocity
v_n = (v + w x c_k) . n_k of its centre c_k, applied there (cdrag (K, 2) = [c_k, l_k]).
Thrust tables are per layer, periodic with the layer's stroke period; a table of one sample is a
constant (the stroke-mean thrust). With tables at several stream speeds (``SwimInputs.inflow``)
each feather's thrust and radial force are read at its own centre's speed along its normal,
v_n above, interpolated linearly between the two nearest speeds (extrapolated linearly beyond the
ends): the flexible chain's loads in the stream the body's motion makes (the stream model; its
drag along n is then part of the table, and cdrag is 0).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from featherstar.integrate.rk4 import K1, N_WORK_ROWS, make_step
from featherstar.swim.layout import (
    B_BUOYANCY_CENTRE, B_DISPLACED_MASS, B_GRAVITY, B_LINEAR_DAMPING, B_MASS, B_QUADRATIC_DAMPING, MODE_ROD, N_STATE,
)

STOP_NONE = 0
STOP_WALL = 1
STOP_FLOOR = 2
STOP_DIVERGED = 3


@numba.njit(cache=True)
def quat_to_matrix(q):
    """(3, 3) rotation body -> world of a unit quaternion [w, x, y, z]."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    R = np.empty((3, 3))
    R[0, 0] = 1 - 2 * (y * y + z * z)
    R[0, 1] = 2 * (x * y - w * z)
    R[0, 2] = 2 * (x * z + w * y)
    R[1, 0] = 2 * (x * y + w * z)
    R[1, 1] = 1 - 2 * (x * x + z * z)
    R[1, 2] = 2 * (y * z - w * x)
    R[2, 0] = 2 * (x * z - w * y)
    R[2, 1] = 2 * (y * z + w * x)
    R[2, 2] = 1 - 2 * (x * x + y * y)
    return R


@numba.njit(cache=True)
def _periodic(tab, n, period, t):
    if n == 1:
        return tab[0]
    s = (t / period - math.floor(t / period)) * n
    i = int(math.floor(s))
    f = s - i
    i0 = i % n
    i1 = (i + 1) % n
    return tab[i0] * (1 - f) + tab[i1] * f


@numba.njit(cache=True)
def _table(tab, n, period, t, inflow, u):
    """Value of table tab (U, S) at time t [s] and stream speed u [m/s] (speeds ``inflow`` (U,))."""
    nu = inflow.shape[0]
    if nu == 1:
        return _periodic(tab[0], n, period, t)
    s = (u - inflow[0]) / (inflow[1] - inflow[0])
    i = min(max(int(math.floor(s)), 0), nu - 2)
    f = s - i
    return _periodic(tab[i], n, period, t) * (1 - f) + _periodic(tab[i + 1], n, period, t) * f


@numba.njit(cache=True, inline="always")
def body_force(y, t, data, F):
    """Body-frame generalised force at state y, time t [s] for inputs data (SwimInputs), written
    into F (6,) [N, N m] (module docstring)."""
    body, M, pos, centre, normal, radial = data.body, data.M, data.pos, data.centre, data.normal, data.radial
    cdrag, layer, on, fz, fx, nsamp, period = data.cdrag, data.layer, data.on, data.fz, data.fx, data.nsamp, data.period
    inflow = data.inflow
    qw, qx, qy, qz = y[3], y[4], y[5], y[6]
    # third row of R (world z in body coordinates); "down" is its negative
    r20 = 2 * (qx * qz - qw * qy)
    r21 = 2 * (qy * qz + qw * qx)
    r22 = 1 - 2 * (qx * qx + qy * qy)
    u, v, w, p, q, r = y[7], y[8], y[9], y[10], y[11], y[12]
    m, mw, g = body[B_MASS], body[B_DISPLACED_MASS], body[B_GRAVITY]
    net = (mw - m) * g                                   # buoyancy minus weight, along world +z
    F[0] = net * r20
    F[1] = net * r21
    F[2] = net * r22
    bx, by, bz = mw * g * r20, mw * g * r21, mw * g * r22   # buoyancy in the body frame
    rbx, rby, rbz = body[B_BUOYANCY_CENTRE], body[B_BUOYANCY_CENTRE + 1], body[B_BUOYANCY_CENTRE + 2]
    F[3] = rby * bz - rbz * by
    F[4] = rbz * bx - rbx * bz
    F[5] = rbx * by - rby * bx
    for k in range(6):
        nk = y[7 + k]
        F[k] -= (body[B_LINEAR_DAMPING + k] + body[B_QUADRATIC_DAMPING + k] * abs(nk)) * nk
    for k in range(pos.shape[0]):
        cx, cy, cz = centre[k, 0], centre[k, 1], centre[k, 2]
        nx, ny, nz = normal[k, 0], normal[k, 1], normal[k, 2]
        vx = u + q * cz - r * cy
        vy = v + r * cx - p * cz
        vz = w + p * cy - q * cx
        vn = vx * nx + vy * ny + vz * nz
        dmag = -(cdrag[k, 0] * abs(vn) + cdrag[k, 1]) * vn
        fx_, fy_, fz_ = dmag * nx, dmag * ny, dmag * nz
        F[0] += fx_
        F[1] += fy_
        F[2] += fz_
        F[3] += cy * fz_ - cz * fy_
        F[4] += cz * fx_ - cx * fz_
        F[5] += cx * fy_ - cy * fx_
        j = layer[k]
        if on[j]:
            a = _table(fz[j], nsamp[j], period[j], t, inflow, vn)
            b = _table(fx[j], nsamp[j], period[j], t, inflow, vn)
            gx = a * nx + b * radial[k, 0]
            gy = a * ny + b * radial[k, 1]
            gz = a * nz + b * radial[k, 2]
            px, py, pz = pos[k, 0], pos[k, 1], pos[k, 2]
            F[0] += gx
            F[1] += gy
            F[2] += gz
            F[3] += py * gz - pz * gy
            F[4] += pz * gx - px * gz
            F[5] += px * gy - py * gx
    P = np.zeros(6)
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += M[i, j] * y[7 + j]
        P[i] = acc
    # Kirchhoff: - w x P_lin ; - v x P_lin - w x P_ang
    F[0] -= q * P[2] - r * P[1]
    F[1] -= r * P[0] - p * P[2]
    F[2] -= p * P[1] - q * P[0]
    F[3] -= (v * P[2] - w * P[1]) + (q * P[5] - r * P[4])
    F[4] -= (w * P[0] - u * P[2]) + (r * P[3] - p * P[5])
    F[5] -= (u * P[1] - v * P[0]) + (p * P[4] - q * P[3])


@numba.njit(cache=True, inline="always")
def rhs_into(y, t, mode, data, dy, F):
    """dy/dt (N_STATE,) written into ``dy`` for mode MODE_FREE or MODE_ROD; F (6,) is scratch."""
    body_force(y, t, data, F)
    M, Minv = data.M, data.Minv
    for i in range(N_STATE):
        dy[i] = 0.0
    qw, qx, qy, qz = y[3], y[4], y[5], y[6]
    if mode == MODE_ROD:
        # rod: nu = e s, e = world z in body coordinates, w = 0
        e0 = 2 * (qx * qz - qw * qy)
        e1 = 2 * (qy * qz + qw * qx)
        e2 = 1 - 2 * (qx * qx + qy * qy)
        s = y[7] * e0 + y[8] * e1 + y[9] * e2
        meff = 0.0
        for i in range(3):
            for j in range(3):
                ei = e0 if i == 0 else (e1 if i == 1 else e2)
                ej = e0 if j == 0 else (e1 if j == 1 else e2)
                meff += ei * M[i, j] * ej
        sdot = (e0 * F[0] + e1 * F[1] + e2 * F[2]) / meff
        dy[2] = s
        dy[7] = sdot * e0
        dy[8] = sdot * e1
        dy[9] = sdot * e2
        return
    body_kinematics(y, dy)
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += Minv[i, j] * F[j]
        dy[7 + i] = acc


@numba.njit(cache=True, inline="always")
def body_kinematics(y, dy):
    """dy[0:7]: the rates of the body's world position and attitude quaternion [w, x, y, z] from
    its state y (position, quaternion, body-frame velocity y[7:10] [m/s] and rate y[10:13] [rad/s])."""
    qw, qx, qy, qz = y[3], y[4], y[5], y[6]
    u, v, w, p, q, r = y[7], y[8], y[9], y[10], y[11], y[12]
    dy[0] = (1 - 2 * (qy * qy + qz * qz)) * u + 2 * (qx * qy - qw * qz) * v + 2 * (qx * qz + qw * qy) * w
    dy[1] = 2 * (qx * qy + qw * qz) * u + (1 - 2 * (qx * qx + qz * qz)) * v + 2 * (qy * qz - qw * qx) * w
    dy[2] = 2 * (qx * qz - qw * qy) * u + 2 * (qy * qz + qw * qx) * v + (1 - 2 * (qx * qx + qy * qy)) * w
    dy[3] = 0.5 * (-qx * p - qy * q - qz * r)
    dy[4] = 0.5 * (qw * p + qy * r - qz * q)
    dy[5] = 0.5 * (qw * q + qz * p - qx * r)
    dy[6] = 0.5 * (qw * r + qx * q - qy * p)


@numba.njit(cache=True)
def rhs(y, t, mode, data):
    """dy/dt (N_STATE,) (allocating form, for callers outside the integrator)."""
    dy = np.zeros(N_STATE)
    F = np.zeros(6)
    rhs_into(y, t, mode, data, dy, F)
    return dy


@numba.njit(cache=True, inline="always")
def _derivative(t, y, dy, args):
    """rhs_into in the integrator's form; args = (mode, data, F)."""
    mode, data, F = args
    rhs_into(y, t, mode, data, dy, F)


_step = make_step(_derivative)


@numba.njit(cache=True)
def integrate(y0, t0, steps, dt, stride, mode, data, lo, hi, radius):
    """RK4 from t0 [s] for ``steps`` steps of dt [s] with inputs data (SwimInputs); sample every
    ``stride`` steps.

    Stops early at a wall (any |position - bound| < radius [m], bounds lo, hi (3,) [m], flag
    STOP_WALL), at the floor in rod mode (STOP_FLOOR) or on non-finite values (STOP_DIVERGED).
    Returns (samples (k, 1 + N_STATE) of [t, y...], final y, final t, stop flag).
    """
    nout = steps // stride + 1
    out = np.zeros((nout, 1 + N_STATE))
    y = y0.copy()
    t = t0
    out[0, 0] = t
    out[0, 1:] = y
    k = 1
    flag = STOP_NONE
    work = np.zeros((N_WORK_ROWS, N_STATE))
    args = (mode, data, np.zeros(6))
    for i in range(steps):
        _derivative(t, y, work[K1], args)
        finite = _step(t, dt, y, work, args)
        t = t0 + (i + 1) * dt
        if not finite:
            flag = STOP_DIVERGED
        else:
            qn = math.sqrt(y[3] ** 2 + y[4] ** 2 + y[5] ** 2 + y[6] ** 2)
            for a in range(3, 7):
                y[a] /= qn
            for a in range(3):
                if y[a] - radius < lo[a] or y[a] + radius > hi[a]:
                    flag = STOP_FLOOR if (mode == MODE_ROD and a == 2) else STOP_WALL
        if flag != STOP_NONE or (i + 1) % stride == 0:
            if k < nout:
                out[k, 0] = t
                out[k, 1:] = y
                k += 1
        if flag != STOP_NONE:
            break
    return out[:k], y, t, flag
