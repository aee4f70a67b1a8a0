"""The chain's response to a unit acceleration of the frame it rides: what a swimming body needs
to couple its own acceleration to its feathers' (``featherstar.swim.flexible_free``).

The chain's accelerations, root force and actuator torque are affine in its frame's in-plane
acceleration (a_x, a_z) and spin acceleration (``featherstar.feather.layout``'s frame fields):
the frame's acceleration enters only the bodies' absolute accelerations b_i (and, for the spin,
their rotary inertia), never the loads, which see velocities. So once ``chain.rhs`` has run at a
state (leaving the bodies' centres and the mass solve's factor in its work array), the change per
unit of each is one linear solve with that factor, without the drag, the trigonometry or the
springs: about a third of a right-hand side. Equal to the difference of two right-hand sides to
round-off (tests/feather/test_frame_response.py).
"""

from __future__ import annotations

import math

import numba

from featherstar.feather.chain import W_C, W_CX, W_CZ, W_FAC, W_J, W_L, W_M, W_MA, W_Q, W_R, W_RX, W_RZ, W_S, W_TAU
from featherstar.feather.layout import OUT_ANGLE, OUT_FX, OUT_FZ, OUT_RATE, OUT_THRUST, OUT_TORQUE, P_LE, P_M, P_MA, \
    P_SERVO, SERVO_ON
from featherstar.integrate.fastmath import FASTMATH

#: The units: the frame's acceleration along the radial axis x, along the thrust axis z, and its
#: spin acceleration (each 1 in SI units: m/s^2, m/s^2, rad/s^2).
UNIT_X, UNIT_Z, UNIT_SPIN = 1, 2, 3


@numba.njit(cache=True, fastmath=FASTMATH, inline="always")
def _field(unit, cx, cz):
    """The absolute acceleration a unit of ``unit`` adds at (cx, cz) in the frame."""
    if unit == UNIT_X:
        return 1.0, 0.0
    if unit == UNIT_Z:
        return 0.0, 1.0
    return cz, -cx                      # spin_acc x r, the spin about the plane's normal


@numba.njit(cache=True, fastmath=FASTMATH)
def frame_unit_response(n, w, p, root, unit, dy, out):
    """The change of dy (state size,) and of out's root force, thrust and torque per unit of
    frame acceleration ``unit`` (UNIT_*), at the state of the last ``chain.rhs`` call on w
    (N_WORK, n), whose out is ``root`` (N_OUT,) (its root angle and rate). dy's angle rows and
    servo row are 0 (the state's rates do not depend on the frame's acceleration)."""
    le = p[P_LE]
    lr = 0.5 * le
    mr = 0.5 * p[P_M]
    mar = 0.5 * p[P_MA]
    phi, phid = root[OUT_ANGLE], root[OUT_RATE]
    spin_acc = 1.0 if unit == UNIT_SPIN else 0.0
    cphi = math.cos(phi)
    sphi = math.sin(phi)
    enx, enz, nnx, nnz = cphi, -sphi, -sphi, -cphi
    rcx = 0.5 * lr * enx
    rcz = 0.5 * lr * enz
    dbx, dbz = _field(unit, rcx, rcz)
    rna = dbx * nnx + dbz * nnz
    gx = mr * dbx + mar * rna * nnx
    gz = mr * dbz + mar * rna * nnz
    fx_root = -gx
    fz_root = -gz
    torque = -(rcx * gz - rcz * gx) + ((mr + mar) * lr * lr / 12.0) * spin_acc
    # The bodies' extra inertial forces -(m b + m_a (b.n) n) and moments -J spin_acc, their
    # generalised forces (suffix sums), then the mass solve with the factor rhs left in w.
    for i in range(n):
        bx, bz = _field(unit, w[W_CX, i], w[W_CZ, i])
        nx = -w[W_S, i]
        nz = -w[W_C, i]
        nb = bx * nx + bz * nz
        w[W_RX, i] = -(w[W_M, i] * bx + w[W_MA, i] * nb * nx)
        w[W_RZ, i] = -(w[W_M, i] * bz + w[W_MA, i] * nb * nz)
        w[W_TAU, i] = -w[W_J, i] * spin_acc
    sx = 0.0
    sz = 0.0
    for j in range(n - 1, -1, -1):
        lj = w[W_L, j]
        rx = 0.5 * lj * w[W_RX, j] + lj * sx
        rz = 0.5 * lj * w[W_RZ, j] + lj * sz
        w[W_Q, j] = -w[W_S, j] * rx - w[W_C, j] * rz + w[W_TAU, j]
        sx += w[W_RX, j]
        sz += w[W_RZ, j]
    bxa = 0.0
    bza = 0.0
    for j in range(n - 1, -1, -1):
        lj = w[W_L, j]
        r = w[W_Q, j] - lj * (-w[W_S, j] * bxa - w[W_C, j] * bza)
        w[W_R, j] = r
        ri = r * w[W_FAC + 2, j]
        bxa += w[W_FAC, j] * ri
        bza += w[W_FAC + 1, j] * ri
    apx = 0.0
    apz = 0.0
    for i in range(n):
        nx = -w[W_S, i]
        nz = -w[W_C, i]
        li = w[W_L, i]
        acc = (w[W_R, i] - (w[W_FAC, i] * apx + w[W_FAC + 1, i] * apz)) * w[W_FAC + 2, i]
        bx, bz = _field(unit, w[W_CX, i], w[W_CZ, i])
        ax = apx + 0.5 * li * acc * nx + bx
        az = apz + 0.5 * li * acc * nz + bz
        na = ax * nx + az * nz
        gx = w[W_M, i] * ax + w[W_MA, i] * na * nx
        gz = w[W_M, i] * az + w[W_MA, i] * na * nz
        fx_root -= gx
        fz_root -= gz
        torque += -(w[W_CX, i] * gz - w[W_CZ, i] * gx) + w[W_J, i] * acc - w[W_TAU, i]
        apx += li * acc * nx
        apz += li * acc * nz
        dy[i] = 0.0
        dy[n + i] = acc
    base = 2 * n
    if p[P_SERVO] == SERVO_ON:
        dy[base] = 0.0
        base += 1
    dy[base] = fz_root
    dy[base + 1] = torque * phid
    out[OUT_FX] = fx_root
    out[OUT_FZ] = fz_root
    out[OUT_THRUST] = fz_root
    out[OUT_TORQUE] = torque
    out[OUT_ANGLE] = 0.0
    out[OUT_RATE] = 0.0
