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
(``featherstar.feather.simulate.time_step``). Eliminating theta' turns each stage's solve into
one n x n symmetric positive definite solve with S = s^2 M0 + (1 + eta s) K, s = 1 / (h gamma),
factored once per step:

    S u_w = s M0 r_w - K r_th,    u_th = (r_th + u_w) / s,    u = r / s for the other states.

The explicit time derivative f_t enters each stage (h gamma_i f_t, the non-autonomous form), by
a forward difference at the step's start: the root's prescribed motion forces the stiff modes,
and without f_t the method loses order there (stage order 1: p* at N = 40 was 30 % off in its
first cycle and 0.37 % after ten at a 2 ms step; with f_t 0.06 % and 0.045 %).

Per step: 5 right-hand sides (RK4: 4) plus one mass matrix and one Cholesky factor. The method
is written in the transformed form of Hairer & Wanner, Solving ODEs II, sec. IV.7 (eq. 7.25),
whose coefficients are computed here from the published (alpha, gamma, b).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from featherstar.feather.chain import W_C, W_S, cholesky, cholesky_solve, mass_matrix, rhs
from featherstar.feather.layout import P_ETA, P_K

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
ORDER = 3
STAGES = 4

# Transformed form: u_i = sum_j gamma_ij k_j; A = alpha Gamma^-1, C = diag(1/gamma) - Gamma^-1,
# m = b Gamma^-1; stage i at t + c_i h with c_i = sum_j alpha_ij.
_GINV = np.linalg.inv(_GAMMA_IJ)
A_T = _ALPHA @ _GINV
C_T = np.diag(1.0 / np.diag(_GAMMA_IJ)) - _GINV
M_T = _B @ _GINV
C_STAGE = _ALPHA.sum(axis=1)
#: gamma_i = sum_j gamma_ij: the weight of the explicit time derivative h f_t in stage i.
G_STAGE = _GAMMA_IJ.sum(axis=1)
#: Relative time offset of the forward difference that gives f_t (the root's prescribed motion).
FT_DELTA = 1e-4

#: Rows of the work array (N_WORK_ROWS, nstate): F0 = f(t, y) on entry (the caller evaluates it
#: to read the outputs at the step's start), the four stage increments, the stage state, a stage
#: derivative.
F0, U1, U2, U3, U4, STAGE, FS, FT = range(8)
N_WORK_ROWS = 8
_U = (U1, U2, U3, U4)


@numba.njit(cache=True)
def _spring_times(n, k, v, out):
    """out (n,) = K v: the spring matrix in the absolute angles (root angle prescribed)."""
    for j in range(n):
        val = v[j] - (v[j - 1] if j > 0 else 0.0)
        if j < n - 1:
            val -= v[j + 1] - v[j]
        out[j] = k * val


@numba.njit(cache=True)
def w_step(seg, tloc, h, y, p, table, n, kw, out, w, wm, m0, sm, tmp):
    """Advance y (nstate,) in place by one ROS34PW2 step of h [s] from tloc [s] into segment seg.

    kw: (N_WORK_ROWS, nstate) with row F0 = rhs at (tloc, y) on entry; out: (N_OUT,) scratch for
    the stage outputs; w: (N_WORK, n) with the body constants; wm, m0, sm: (n, n) scratch (rhs's
    factor, M0, S); tmp: (2, n) scratch. Returns False if a component of the new y is not finite.
    """
    nstate = y.shape[0]
    k = p[P_K]
    eta = p[P_ETA]
    s = 1.0 / (h * GAMMA)
    for i in range(n):
        w[W_C, i] = math.cos(y[i])
        w[W_S, i] = math.sin(y[i])
    mass_matrix(n, w, m0)
    ks = (1.0 + eta * s) * k
    for i in range(n):
        for j in range(n):
            sm[i, j] = s * s * m0[i, j]
        sm[i, i] += ks * (2.0 if i < n - 1 else 1.0)
        if i > 0:
            sm[i, i - 1] -= ks
            sm[i - 1, i] -= ks
    cholesky(n, sm)
    # f_t at the step's start, by a forward difference in time at fixed state: the root's motion
    # forces the stiff modes, and leaving f_t out costs order there (order reduction).
    dt_ft = FT_DELTA * h
    rhs(seg, tloc + dt_ft, y, p, table, n, kw[FT], out, w, wm)
    for q in range(nstate):
        kw[FT, q] = (kw[FT, q] - kw[F0, q]) / dt_ft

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
            rhs(seg, tloc + C_STAGE[st] * h, stage, p, table, n, kw[FS], out, w, wm)
            for q in range(nstate):
                v = kw[FS, q]
                for j in range(st):
                    v += C_T[st, j] / h * kw[_U[j], q]
                r[q] = v + h * G_STAGE[st] * kw[FT, q]
        # Solve W u = r in place: S u_w = s M0 r_w - K r_th, u_th = (r_th + u_w) / s.
        rhs_w = tmp[0]
        _spring_times(n, k, r[:n], tmp[1])
        for i in range(n):
            v = 0.0
            for j in range(n):
                v += m0[i, j] * r[n + j]
            rhs_w[i] = s * v - tmp[1, i]
        cholesky_solve(n, sm, rhs_w)
        for i in range(n):
            r[i] = (r[i] + rhs_w[i]) / s
            r[n + i] = rhs_w[i]
        for q in range(2 * n, nstate):
            r[q] = r[q] / s

    finite = True
    for q in range(nstate):
        v = y[q]
        for j in range(STAGES):
            v += M_T[j] * kw[_U[j], q]
        y[q] = v
        if not math.isfinite(v):
            finite = False
    return finite
