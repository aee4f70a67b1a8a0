"""Linearly implicit stepping of the feather chain: the Rosenbrock-W method ROS34PW2.

Why: explicit RK4 is stable only for h < 2.83 / omega_max, and the chain's highest natural
frequency omega_max grows as N^2 (a spurious, barely excited mode), so RK4's step shrinks 4x each
time N doubles whatever the stroke needs. A W-method solves, per stage, one linear system with
W = I / (h gamma) - J for a matrix J that need not be the exact Jacobian: any J keeps the method's
order (Rang & Angermann 2005, BIT 45:761-787, method ROS34PW2: 4 stages, order 3 for any J,
L-stable, stiffly accurate). We take for J the chain's stiff part alone: the springs and their
dampers seen through the mass matrix at the step's start,

    J = [[0, I], [-M0^-1 K, -eta M0^-1 K]]   (on theta, theta'; 0 for the other states),

with K the constant spring matrix in the absolute angles (k on the diagonal, 2k for the inner
bodies, -k beside it) and M0 = M(theta at the step start) including the added mass. Then the
high modes are damped (L-stable) instead of limiting the step, which accuracy alone sets
(``featherstar.feather.plan.time_step``). Eliminating theta' turns each stage's solve into
one n x n symmetric positive definite solve with S = s^2 M0 + (1 + eta s) K, s = 1 / (h gamma):

    S u_w = s M0 r_w - K r_th,    u_th = (r_th + u_w) / s,    u = r / s for the other states.

K couples neighbours only, so S / s^2 is the mass matrix plus joint springs, and the chain's
O(n) articulated-inertia recursion solves it (``featherstar.feather.chain.chain_factor`` once per
step; per stage its two passes, fused with M0 r_w in ``w_solve``): nothing is formed or factored
densely.

The explicit time derivative f_t enters each stage (h gamma_i f_t, the non-autonomous form), by
a forward difference of the generalised forces at the step's start (``w_prepare``; the mass
matrix does not depend on time): the root's prescribed motion forces the stiff modes,
and without f_t the method loses order there (stage order 1: p* at N = 40 was 30 % off in its
first cycle and 0.37 % after ten at a 2 ms step; with f_t 0.06 % and 0.045 %).

Per step: 4 right-hand sides (RK4: 4), one evaluation of the forces for f_t (in ramps only) and O(n) solves.
``w_trial`` also returns the error estimate of the embedded second-order solution (b-hat), for
the optional step-size control (``featherstar.feather.kernel``). The method
is written in the transformed form of Hairer & Wanner, Solving ODEs II, sec. IV.7 (eq. 7.25),
whose coefficients are computed here from the published (alpha, gamma, b).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from featherstar.feather.chain import (
    W_C, W_C0, W_FAC, W_J, W_L, W_Q, W_QF, W_S, W_S0, W_SFAC, body_frame, chain_factor, chain_solve,
    generalised_forces, rhs,
)
from featherstar.feather.layout import P_ERR_RATE, P_ETA, P_FALL, P_K, P_RISE
from featherstar.integrate.fastmath import FASTMATH

#: ROS34PW2 (Rang & Angermann 2005, table 4.1): gamma, alpha_ij, gamma_ij (i > j) and b.
GAMMA = 0.435866521508459
_ALPHA = np.array([
    [0.0, 0.0, 0.0, 0.0],
    [0.87173304301691801, 0.0, 0.0, 0.0],
    [0.84457060015369423, -0.11299064236484185, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
])
_GAMMA_IJ = np.array([
    [GAMMA, 0.0, 0.0, 0.0],
    [-0.87173304301691801, GAMMA, 0.0, 0.0],
    [-0.90338057013044082, 0.054180672388095326, GAMMA, 0.0],
    [0.24212380706095346, -1.2232505839045147, 0.54526025533510214, GAMMA],
])
_B = np.array([0.24212380706095346, -1.2232505839045147, 1.5452602553351020, GAMMA])
#: The embedded second-order solution's weights b-hat (same table): b - b-hat estimates the
#: local error of the third-order solution (error per step O(h^3)), which sets the adaptive step.
_B_HAT = np.array([0.37810903145819369, -0.096042292212423178, 0.5, 0.2179332607542295])
ORDER = 3
EMBEDDED_ORDER = 2
STAGES = 4

# Transformed form: u_i = sum_j gamma_ij k_j; A = alpha Gamma^-1, C = diag(1/gamma) - Gamma^-1,
# m = b Gamma^-1; stage i at t + c_i h with c_i = sum_j alpha_ij.
_GINV = np.linalg.inv(_GAMMA_IJ)
A_T = _ALPHA @ _GINV
C_T = np.diag(1.0 / np.diag(_GAMMA_IJ)) - _GINV
M_T = _B @ _GINV
#: Weights of the error estimate y - y_hat = sum_j E_T[j] u_j.
E_T = (_B - _B_HAT) @ _GINV
C_STAGE = _ALPHA.sum(axis=1)
#: gamma_i = sum_j gamma_ij: the weight of the explicit time derivative h f_t in stage i.
G_STAGE = _GAMMA_IJ.sum(axis=1)
#: Time offset of the forward difference that gives f_t, relative to the shorter ramp.
FT_DELTA = 1e-6

#: Rows of the work array (N_WORK_ROWS, nstate): F0 = f(t, y) on entry (the caller evaluates it
#: to read the outputs at the step's start), the four stage increments, the stage state, a stage
#: derivative, f_t.
F0, U1, U2, U3, U4, STAGE, FS, FT = range(8)
N_WORK_ROWS = 8
_U = (U1, U2, U3, U4)


@numba.njit(cache=True, fastmath=FASTMATH)
def w_step(seg, tloc, h, y, p, table, n, kw, out, w, tmp):
    """Advance y (nstate,) in place by one ROS34PW2 step of h [s] from tloc [s] into segment seg.

    On entry rhs has just been evaluated at (tloc, y) into kw's row F0 with this w (see
    ``w_prepare``). kw: (N_WORK_ROWS, nstate); out: (N_OUT,) scratch for the stage outputs; w:
    (N_WORK, n) with the body constants; tmp: (2, n) scratch. Returns False if a component of
    the new y is not finite.
    """
    w_prepare(seg, tloc, y, p, table, n, kw, w)
    w_stages(seg, tloc, h, y, p, table, n, kw, out, w, tmp)
    finite = True
    for q in range(y.shape[0]):
        v = y[q]
        for j in range(STAGES):
            v += M_T[j] * kw[_U[j], q]
        y[q] = v
        if not math.isfinite(v):
            finite = False
    return finite


@numba.njit(cache=True, fastmath=FASTMATH)
def w_prepare(seg, tloc, y, p, table, n, kw, w):
    """What a step from (tloc, y) needs whatever its length: M0 = M(theta) (as theta's cos and
    sin in w's rows W_C0, W_S0), and the time derivative f_t into kw's row FT. Call it right
    after rhs at (tloc, y) (which left the generalised forces Q in w[W_QF]).

    f_t is a forward difference of Q in time at fixed state, solved with M0 (the mass matrix
    does not depend on time): only the rates depend on time through the root's motion; the
    angles' f_t is 0 and the thrust and work quadratures get 0 (a W-method keeps its order for
    any approximation of the Jacobian, f_t included, and these do not feed back). In a hold
    (segments 1 and 3) the command is constant and f_t is exactly 0: no evaluation.
    """
    nstate = y.shape[0]
    delta = FT_DELTA * min(p[P_RISE], p[P_FALL])
    ft = kw[FT]
    for j in range(n):
        w[W_C0, j] = w[W_C, j]  # rhs at (tloc, y) left cos, sin of these angles there
        w[W_S0, j] = w[W_S, j]
        ft[n + j] = w[W_QF, j]
    if seg == 1 or seg == 3:  # a hold: the root's command is constant, so f does not depend on t
        for q in range(nstate):
            ft[q] = 0.0
        return
    generalised_forces(seg, tloc + delta, y, p, table, n, w)
    for j in range(n):
        ft[j] = (w[W_Q, j] - ft[n + j]) / delta
    chain_solve(n, w, W_C0, W_S0, ft[:n], 0.0)
    for j in range(n):
        ft[n + j] = ft[j]
        ft[j] = 0.0
    for q in range(2 * n, nstate):
        ft[q] = 0.0


@numba.njit(cache=True, fastmath=FASTMATH)
def w_trial(seg, tloc, h, y, ynew, p, table, n, kw, out, w, tmp, tol):
    """One ROS34PW2 step of h [s] from (tloc, y) into ynew (nstate,), y unchanged; returns the
    error norm of the step (``error_norm``; inf if ynew is not finite): accept it when <= 1.

    Arrays as for ``w_step``, with w_prepare's M0 and f_t at (tloc, y); tol: the relative
    tolerance (row field ``tolerance``).
    """
    w_stages(seg, tloc, h, y, p, table, n, kw, out, w, tmp)
    nstate = y.shape[0]
    err = kw[STAGE]
    for q in range(nstate):
        v = y[q]
        e = 0.0
        for j in range(STAGES):
            v += M_T[j] * kw[_U[j], q]
            e += E_T[j] * kw[_U[j], q]
        ynew[q] = v
        err[q] = e
        if not math.isfinite(v):
            return math.inf
    return error_norm(y, ynew, err, n, tol, p[P_ERR_RATE])


@numba.njit(cache=True, fastmath=FASTMATH)
def error_norm(y, ynew, err, n, tol, rate_scale):
    """RMS over the angles, rates and a servo's angle (not the thrust and work integrals,
    quadratures that follow the state) of err_i / (tol (c_i + max(|y_i|, |ynew_i|))), c_i = 1 rad
    for angles and rate_scale [rad/s] for rates: a mixed absolute and relative tolerance ``tol``
    on the local error estimate err (nstate,)."""
    acc = 0.0
    count = err.shape[0] - 2
    for q in range(count):
        c = rate_scale if n <= q < 2 * n else 1.0
        sc = tol * (c + max(abs(y[q]), abs(ynew[q])))
        r = err[q] / sc
        acc += r * r
    return math.sqrt(acc / count)


@numba.njit(cache=True, fastmath=FASTMATH)
def w_stages(seg, tloc, h, y, p, table, n, kw, out, w, tmp):
    """The four stage increments of a ROS34PW2 step into kw's rows U1..U4 (arrays as for
    w_trial): one rhs and one O(n) solve with S = s^2 M0 + (1 + eta s) K per later stage."""
    nstate = y.shape[0]
    k = p[P_K]
    s = 1.0 / (h * GAMMA)
    # S's factor at this step's M0 and h, for the four stage solves.
    chain_factor(n, w, W_C0, W_S0, (1.0 + p[P_ETA] * s) * k / (s * s), W_SFAC)
    for st in range(STAGES):
        r = kw[_U[st]]
        if st == 0:
            for q in range(nstate):
                r[q] = kw[F0, q] + h * G_STAGE[0] * kw[FT, q]
        else:
            stage = kw[STAGE]
            for q in range(nstate):
                v = y[q]
                for j in range(st):
                    v += A_T[st, j] * kw[_U[j], q]
                stage[q] = v
            rhs(seg, tloc + C_STAGE[st] * h, stage, p, table, n, kw[FS], out, w, tmp)
            for q in range(nstate):
                v = kw[FS, q]
                for j in range(st):
                    v += C_T[st, j] / h * kw[_U[j], q]
                r[q] = v + h * G_STAGE[st] * kw[FT, q]
        w_solve(n, s, k, p[P_ETA], r, w, tmp)


@numba.njit(cache=True, fastmath=FASTMATH)
def w_solve(n, s, k, eta, r, w, tmp):
    """Solve W u = r in place (r (nstate,)), W = s I - J with J the stiff part (module docstring):
    S u_w = s M0 r_w - K r_th, u_th = (r_th + u_w) / s, u = r / s for the other states, with
    S = s^2 (M0 + kappa K / k), kappa = (1 + eta s) k / s^2, solved in O(n) with the factor that
    ``featherstar.feather.chain.chain_factor`` left in w's rows W_SFAC.. (M0 from w's rows W_C0,
    W_S0); tmp (2, n) scratch.

    Three O(n) passes: outwards the centre accelerations a_j = sum_k B_jk n_k v_k of v = r_w;
    inwards the rows of M0 v (L_j n_j . P_j + (L_j / 2)(m_j + ma_j) n_j . a_j + J_j v_j, P_j the
    inertial force of the bodies beyond j), K r_th and ``chain.chain_apply``'s inward recursion
    together; outwards the solution (``chain_apply``'s second pass) and u. Equal to the dense W
    to round-off (tests/feather/test_rosenbrock.py)."""
    nstate = r.shape[0]
    inv_s2 = 1.0 / (s * s)
    kappa = (1.0 + eta * s) * k * inv_s2
    apx = 0.0
    apz = 0.0
    for j in range(n):  # centre accelerations of M0 r_w into the scratch rows
        lj = w[W_L, j]
        nx = -w[W_S0, j]
        nz = -w[W_C0, j]
        v = r[n + j]
        w[W_FAC, j] = apx + 0.5 * lj * nx * v
        w[W_FAC + 1, j] = apz + 0.5 * lj * nz * v
        apx += lj * nx * v
        apz += lj * nz * v
    px = 0.0
    pz = 0.0
    bx = 0.0
    bz = 0.0
    gam = 0.0
    for j in range(n - 1, -1, -1):
        lj, nx, nz, mj, maj = body_frame(w, W_C0, W_S0, j)
        ax = w[W_FAC, j]
        az = w[W_FAC + 1, j]
        na = nx * ax + nz * az
        m_r = lj * (nx * px + nz * pz) + 0.5 * lj * (mj + maj) * na + w[W_J, j] * r[n + j]
        px += mj * ax + maj * na * nx
        pz += mj * az + maj * na * nz
        spring = r[j] - (r[j - 1] if j > 0 else 0.0)
        if j < n - 1:
            spring -= r[j + 1] - r[j]
        x = (s * m_r - k * spring) * inv_s2
        rr = x - lj * (nx * bx + nz * bz) + gam
        tmp[0, j] = rr
        ri = rr * w[W_SFAC + 2, j]
        bx += w[W_SFAC + 3, j] * ri
        bz += w[W_SFAC + 4, j] * ri
        gam = kappa * ri
    apx = 0.0
    apz = 0.0
    prev = 0.0
    for j in range(n):
        acc = (tmp[0, j] - (w[W_SFAC, j] * apx + w[W_SFAC + 1, j] * apz) + kappa * prev) * w[W_SFAC + 2, j]
        prev = acc
        lj = w[W_L, j]
        apx -= lj * w[W_S0, j] * acc
        apz -= lj * w[W_C0, j] * acc
        r[j] = (r[j] + acc) / s
        r[n + j] = acc
    for q in range(2 * n, nstate):
        r[q] = r[q] / s
