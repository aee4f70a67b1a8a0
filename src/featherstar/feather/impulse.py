"""Corner impulses of the feather chain: a jump of the root rate passed on to the bodies.

A linear ramp's rate jumps at its corners. The root half-element follows the jump and passes
an impulse to the chain through the pin at the first spring: the bodies' rates jump so that
their generalised momenta are kept (``corner_impulse``), and the root's impulse and the kinetic
energy it gives enter the thrust and work integrals. (Leaving it out, as the first version did,
is an O(l_e) error that is large in practice: controller 1 with linear ramps read 7.7 mN at
N = 10 against 10.6 mN in the limit.) The default cosine ramp has no jumps.
"""

from __future__ import annotations

import math

import numba

from featherstar.feather.chain import W_C, W_J, W_L, W_M, W_MA, W_Q, W_RX, W_RZ, W_S, mass_solve, project_forces
from featherstar.feather.layout import P_LE, P_M, P_MA
from featherstar.integrate.fastmath import FASTMATH


@numba.njit(cache=True, fastmath=FASTMATH)
def momentum_energy(y, phi, phid, p, n, w):
    """(z momentum [N s], kinetic energy [J]) of the feather and its added mass at state y with
    the root half-element at angle phi [rad] turning at phid [rad/s]."""
    lr = 0.5 * p[P_LE]
    mr = 0.5 * p[P_M]
    mar = 0.5 * p[P_MA]
    nnx, nnz = -math.sin(phi), -math.cos(phi)
    # Root half-element: its centre moves normal to it, so G v = (m + m_a) v.
    vzr = 0.5 * lr * phid * nnz
    vn = 0.5 * lr * phid
    pz = (mr + mar) * vzr
    energy = 0.5 * (mr + mar) * vn * vn + 0.5 * ((mr + mar) * lr * lr / 12.0) * phid * phid
    vx_acc = lr * phid * nnx
    vz_acc = lr * phid * nnz
    for i in range(n):
        om = y[n + i]
        li = w[W_L, i]
        nx = -math.sin(y[i])
        nz = -math.cos(y[i])
        vx = vx_acc + 0.5 * li * om * nx
        vz = vz_acc + 0.5 * li * om * nz
        vnorm = vx * nx + vz * nz
        pz += w[W_M, i] * vz + w[W_MA, i] * vnorm * nz
        energy += 0.5 * w[W_M, i] * (vx * vx + vz * vz) + 0.5 * w[W_MA, i] * vnorm * vnorm \
            + 0.5 * w[W_J, i] * om * om
        vx_acc += li * om * nx
        vz_acc += li * om * nz
    return pz, energy


@numba.njit(cache=True, fastmath=FASTMATH)
def corner_impulse(y, phi, rate_before, rate_after, p, n, w, wm):
    """Apply a jump of the root rate (a linear ramp's corner) to the chain, in place.

    The pin at the first spring moves the whole chain's velocity by lr * (jump) * n_root; the
    bodies' rates jump so that their generalised momenta are unchanged (the impulse reaches them
    only through that pin): M dtheta' = -c dphi', c_j = sum_i (B_ij n_j)^T G_i (lr n_root). The
    root's impulse is added to the thrust integral (the feather's z momentum falls by what the
    root receives) and the kinetic energy gained to the actuator's work integral.
    """
    jump = rate_after - rate_before
    lr = 0.5 * p[P_LE]
    bx = lr * jump * -math.sin(phi)
    bz = lr * jump * -math.cos(phi)
    pz0, e0 = momentum_energy(y, phi, rate_before, p, n, w)
    for i in range(n):
        w[W_C, i] = math.cos(y[i])
        w[W_S, i] = math.sin(y[i])
        nx = -w[W_S, i]
        nz = -w[W_C, i]
        nb = bx * nx + bz * nz
        w[W_RX, i] = -(w[W_M, i] * bx + w[W_MA, i] * nb * nx)
        w[W_RZ, i] = -(w[W_M, i] * bz + w[W_MA, i] * nb * nz)
    project_forces(n, w, False)
    mass_solve(n, w, wm)
    for i in range(n):
        y[n + i] += w[W_Q, i]
    pz1, e1 = momentum_energy(y, phi, rate_after, p, n, w)
    nstate = y.shape[0]
    y[nstate - 2] -= pz1 - pz0
    y[nstate - 1] += e1 - e0
