"""The chain's right-hand side and solves for L designs at once, the lane axis last.

The same arithmetic as ``featherstar.feather.chain`` (``generalised_forces``, ``rhs``,
``chain_factor``) and ``featherstar.feather.rosenbrock`` (``w_solve``), for L designs of one
element count n side by side: every array ends in a contiguous lane axis (y (nstate, L), the
work array w (N_WORK, n, L), the rows p (N_PARAMS, L)) and every loop over bodies has an inner
loop over the lanes, with no call and no branch in it, which LLVM vectorises (4 doubles per AVX2
register). Each lane has its own segment and time (seg, tloc (L,)).

What the lanes support (``lane_eligible``): power-law drag, no servo, the cosine ramp (no corner
impulses); other designs run in the scalar kernels. Their branches become arithmetic that gives
the same numbers: the drag of a medium without density is computed and is exactly 0; a power
law's c1 = 0 adds exactly 0. The sines and cosines are ``featherstar.integrate.sincos``'s (within
an ulp or two of libm's), so results equal the scalar kernel's to round-off, not bit for bit.

Per-lane carried sums of the chain's recursions live in rows of the scratch array acc (N_ACC, L)
(so that a lane's sum stays in its own vector slot); the root half-element's motion and loads in
rows of root (N_ROOT, L). Every function here is compiled ``noalias``
(``featherstar.integrate.noalias``): its array arguments must not overlap where one is written.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from featherstar.feather.chain import (
    W_BX, W_BZ, W_C, W_C0, W_CX, W_CZ, W_FAC, W_FX, W_FZ, W_J, W_L, W_M, W_MA, W_Q, W_QF, W_RX, W_RZ, W_S, W_S0,
    W_SFAC, W_TAU, W_WN,
)
from featherstar.feather import layout
from featherstar.feather.layout import (
    OUT_ANGLE, OUT_FX, OUT_FZ, OUT_RATE, OUT_THRUST, OUT_TORQUE, P_AMP, P_CENT_XX, P_CENT_XZ, P_CENT_ZZ, P_CN0,
    P_CN1, P_CT0, P_CT1, P_DKIND, P_ETA, P_FALL, P_FRAME_ACC, P_FRAME_ACC_X, P_INFLOW, P_INFLOW_X, P_K, P_LE, P_M,
    P_MA, P_NU, P_RHO, P_RISE, P_SERVO, P_SHAPE, P_SPIN, P_SPIN_ACC, P_UP_X, P_UP_Z, P_WIDTH, P_WNET, SERVO_OFF,
)
from featherstar.hydro.drag_kernel import GAUSS, KIND_POWER_LAW
from featherstar.integrate import noalias
from featherstar.integrate.fastmath import FASTMATH
from featherstar.integrate.sincos import sincos_rows
from featherstar.stroke.shapes import SHAPES


_COSINE = SHAPES["cosine"]

# Rows of root (N_ROOT, L): the root half-element's motion and loads (chain.generalised_forces'
# return values), then the drag constants of each lane.
(R_PHI, R_PHID, R_PHIDD, R_LR, R_MR, R_MAR, R_ENX, R_ENZ, R_NNX, R_NNZ, R_RAX, R_RAZ, R_RNA, R_RFX, R_RFZ,
 R_RTAU, R_CN1, R_CT1, R_ARG, R_SIN, R_COS) = range(21)
N_ROOT = 21
# Rows of acc (N_ACC, L): carried sums of the recursions.
N_ACC = 10

#: The lane loops' decorator: noalias (``featherstar.integrate.noalias``), numpy error model.
_LANE_JIT = noalias.njit(cache=True, fastmath=FASTMATH)


def lane_eligible(p: np.ndarray) -> bool:
    """Whether a design (its row p) runs in the lanes: power-law drag, no servo, cosine ramps, on
    a fixed rig (every frame field of ``layout.FRAME_FIELDS`` at its default but the inflow)."""
    row = layout.unpack(p)
    rig = all(getattr(row, name) == value for name, value in layout.FRAME_FIELDS.items() if name != "inflow")
    return bool(rig and p[P_DKIND] == KIND_POWER_LAW and p[P_SERVO] == SERVO_OFF and p[P_SHAPE] == _COSINE)


@_LANE_JIT
def body_constants_lanes(p, n, w, lane):
    """chain.body_constants for one lane of w (N_WORK, n, L) from its row p (N_PARAMS,)."""
    le = p[P_LE]
    for i in range(n):
        f = 0.5 if i == n - 1 else 1.0
        w[W_L, i, lane] = f * le
        w[W_M, i, lane] = f * p[P_M]
        w[W_MA, i, lane] = f * p[P_MA]
        w[W_J, i, lane] = (w[W_M, i, lane] + w[W_MA, i, lane]) * w[W_L, i, lane] ** 2 / 12.0
        w[W_WN, i, lane] = f * p[P_WNET]


@numba.njit(cache=True, fastmath=FASTMATH, inline="always")
def _speed_coef(speed, c0, c1):
    """drag_kernel.speed_times_coefficient of the power law, without its c1 == 0 branch."""
    return c0 * speed + c1 * math.sqrt(speed)


@numba.njit(cache=True, fastmath=FASTMATH, inline="always")
def _drag(vx, vz, om, ex, ez, nx, nz, length, rho, area, cn0, cn1, ct0, ct1):
    """drag_kernel.element_drag of the power law, its Gauss loop written out."""
    ut = vx * ex + vz * ez
    unc = vx * nx + vz * nz
    ft = -0.5 * rho * area * _speed_coef(abs(ut), ct0, ct1) * ut
    fx = ft * ex
    fz = ft * ez
    sg = -GAUSS * length
    un = unc + sg * om
    fn = -0.25 * rho * area * _speed_coef(abs(un), cn0, cn1) * un
    fx += fn * nx
    fz += fn * nz
    tau = sg * fn
    sg = GAUSS * length
    un = unc + sg * om
    fn = -0.25 * rho * area * _speed_coef(abs(un), cn0, cn1) * un
    fx += fn * nx
    fz += fn * nz
    tau += sg * fn
    return fx, fz, tau


@_LANE_JIT
def root_motion_lanes(seg, tloc, p, root):
    """Each lane's stroke angle, rate and acceleration (stroke.compiled.segment_angle_rate_acc
    of the cosine ramp) into root's rows R_PHI, R_PHID, R_PHIDD."""
    lanes = root.shape[1]
    for l in range(lanes):
        dur = p[P_RISE, l] if seg[l] == 0 else p[P_FALL, l]
        root[R_ARG, l] = math.pi * (tloc[l] / dur)
    sincos_rows(root[R_ARG:R_ARG + 1], root[R_SIN:R_SIN + 1], root[R_COS:R_COS + 1], 1)
    for l in range(lanes):
        amp = p[P_AMP, l]
        s = seg[l]
        c = root[R_COS, l]
        v = 0.5 - 0.5 * c
        d = 0.5 * math.pi * root[R_SIN, l]
        dd = 0.5 * math.pi ** 2 * c
        rise = p[P_RISE, l]
        fall = p[P_FALL, l]
        if s == 0:
            phi, phid, phidd = amp * v, amp * d / rise, amp * dd / rise ** 2
        elif s == 2:
            phi, phid, phidd = amp * (1.0 - v), -amp * d / fall, -amp * dd / fall ** 2
        elif s == 1:
            phi, phid, phidd = amp, 0.0, 0.0
        else:
            phi, phid, phidd = 0.0, 0.0, 0.0
        root[R_PHI, l] = phi
        root[R_PHID, l] = phid
        root[R_PHIDD, l] = phidd


@numba.njit(cache=True, fastmath=FASTMATH)
def generalised_forces_lanes(seg, tloc, y, p, n, w, acc, root):
    """chain.generalised_forces for every lane: Q into w[W_Q], the rows rhs needs after the
    mass solve into w, the root half-element's motion and loads into root."""
    _generalised_forces_lanes_rows(seg, tloc, y, p, n, acc, root, w[W_S], w[W_C], w[W_L], w[W_WN], w[W_J], w[W_M],
                                   w[W_MA], w[W_RX], w[W_RZ], w[W_FX], w[W_FZ], w[W_BX], w[W_BZ], w[W_TAU], w[W_CX],
                                   w[W_CZ], w[W_Q])


@_LANE_JIT
def _generalised_forces_lanes_rows(seg, tloc, y, p, n, acc, root, w0_, w1_, w2_, w3_, w4_, w5_, w6_, w7_, w8_, w9_,
                                   w10_, w11_, w12_, w13_, w14_, w15_, w16_):
    """generalised_forces_lanes on w's rows as separate arrays (W_S, W_C, W_L, W_WN, W_J, W_M, W_MA, W_RX, W_RZ, W_FX,
    W_FZ, W_BX, W_BZ, W_TAU, W_CX, W_CZ, W_Q): no two alias."""
    lanes = y.shape[1]
    root_motion_lanes(seg, tloc, p, root)
    sincos_rows(y, w0_, w1_, n)
    for l in range(lanes):
        root[R_ARG, l] = root[R_PHI, l]
    sincos_rows(root[R_ARG:R_ARG + 1], root[R_SIN:R_SIN + 1], root[R_COS:R_COS + 1], 1)
    for l in range(lanes):
        le = p[P_LE, l]
        rho = p[P_RHO, l]
        width = p[P_WIDTH, l]
        re_per_speed = width / p[P_NU, l]
        cn1 = p[P_CN1, l] / math.sqrt(re_per_speed)
        ct1 = p[P_CT1, l] / math.sqrt(re_per_speed)
        root[R_CN1, l] = cn1
        root[R_CT1, l] = ct1
        phid = root[R_PHID, l]
        phidd = root[R_PHIDD, l]
        spin, spin_acc = p[P_SPIN, l], p[P_SPIN_ACC, l]
        axx, azz = p[P_CENT_XX, l], p[P_CENT_ZZ, l]
        axz = p[P_CENT_XZ, l] + spin_acc
        azx = p[P_CENT_XZ, l] - spin_acc
        lr = 0.5 * le
        mr = 0.5 * p[P_M, l]
        mar = 0.5 * p[P_MA, l]
        cphi = root[R_COS, l]
        sphi = root[R_SIN, l]
        enx, enz, nnx, nnz = cphi, -sphi, -sphi, -cphi
        rcx = 0.5 * lr * enx
        rcz = 0.5 * lr * enz
        rvx = 0.5 * lr * phid * nnx
        rvz = 0.5 * lr * phid * nnz
        rax = (0.5 * lr * (phidd * nnx - phid * phid * enx) + p[P_FRAME_ACC_X, l] + axx * rcx + axz * rcz
               + 2.0 * spin * rvz)
        raz = (0.5 * lr * (phidd * nnz - phid * phid * enz) + p[P_FRAME_ACC, l] + azx * rcx + azz * rcz
               - 2.0 * spin * rvx)
        rfx, rfz = -0.5 * p[P_WNET, l] * p[P_UP_X, l], -0.5 * p[P_WNET, l] * p[P_UP_Z, l]
        rwx = rvx + p[P_INFLOW_X, l] + spin * rcz
        rwz = rvz + p[P_INFLOW, l] - spin * rcx
        rtau = -((mr + mar) * lr * lr / 12.0) * spin_acc
        dfx, dfz, dtau = _drag(rwx, rwz, phid + spin, enx, enz, nnx, nnz, lr, rho, width * lr, p[P_CN0, l], cn1,
                               p[P_CT0, l], ct1)
        rfx += dfx
        rfz += dfz
        rtau += dtau
        rvt = rwx * enx + rwz * enz
        rfx += mar * (phid + spin) * rvt * nnx
        rfz += mar * (phid + spin) * rvt * nnz
        root[R_LR, l] = lr
        root[R_MR, l] = mr
        root[R_MAR, l] = mar
        root[R_ENX, l] = enx
        root[R_ENZ, l] = enz
        root[R_NNX, l] = nnx
        root[R_NNZ, l] = nnz
        root[R_RAX, l] = rax
        root[R_RAZ, l] = raz
        root[R_RNA, l] = rax * nnx + raz * nnz
        root[R_RFX, l] = rfx
        root[R_RFZ, l] = rfz
        root[R_RTAU, l] = rtau
        acc[0, l] = lr * phid * nnx  # vx_acc
        acc[1, l] = lr * phid * nnz  # vz_acc
        acc[2, l] = lr * (phidd * nnx - phid * phid * enx)  # px_acc
        acc[3, l] = lr * (phidd * nnz - phid * phid * enz)  # pz_acc
        acc[4, l] = lr * enx  # cx_acc
        acc[5, l] = lr * enz  # cz_acc
    # The bodies on a fixed rig (lane_eligible): the frame's acceleration, spin and radial
    # inflow are 0 and up is +z, so their terms (each exactly 0 in chain.generalised_forces) go.
    for i in range(n):
        for l in range(lanes):
            om = y[n + i, l]
            li = w2_[i, l]
            sn = w0_[i, l]
            cs = w1_[i, l]
            nx = -sn
            nz = -cs
            ex = cs
            ez = -sn
            cx = acc[4, l] + 0.5 * li * ex
            cz = acc[5, l] + 0.5 * li * ez
            wx = acc[0, l] + 0.5 * li * om * nx
            vz = acc[1, l] + 0.5 * li * om * nz
            bx = acc[2, l] - 0.5 * li * om * om * ex
            bz = acc[3, l] - 0.5 * li * om * om * ez
            wz = vz + p[P_INFLOW, l]
            fx, fz, tau = _drag(wx, wz, om, ex, ez, nx, nz, li, p[P_RHO, l], p[P_WIDTH, l] * li, p[P_CN0, l],
                                root[R_CN1, l], p[P_CT0, l], root[R_CT1, l])
            fz -= w3_[i, l]
            mi = w5_[i, l]
            mai = w6_[i, l]
            vt = wx * ex + wz * ez
            fx += mai * om * vt * nx
            fz += mai * om * vt * nz
            nb = bx * nx + bz * nz
            w7_[i, l] = fx - (mi * bx + mai * nb * nx)
            w8_[i, l] = fz - (mi * bz + mai * nb * nz)
            w9_[i, l] = fx
            w10_[i, l] = fz
            w11_[i, l] = bx
            w12_[i, l] = bz
            w13_[i, l] = tau
            w14_[i, l] = cx
            w15_[i, l] = cz
            acc[0, l] += li * om * nx
            acc[1, l] += li * om * nz
            acc[2, l] -= li * om * om * ex
            acc[3, l] -= li * om * om * ez
            acc[4, l] += li * ex
            acc[5, l] += li * ez
    # chain.project_forces with the bodies' moments, then the springs and dampers.
    for l in range(lanes):
        acc[0, l] = 0.0
        acc[1, l] = 0.0
    for j in range(n - 1, -1, -1):
        for l in range(lanes):
            lj = w2_[j, l]
            rx = 0.5 * lj * w7_[j, l] + lj * acc[0, l]
            rz = 0.5 * lj * w8_[j, l] + lj * acc[1, l]
            w16_[j, l] = -w0_[j, l] * rx - w1_[j, l] * rz + w13_[j, l]
            acc[0, l] += w7_[j, l]
            acc[1, l] += w8_[j, l]
    for l in range(lanes):
        mom = p[P_K, l] * ((y[0, l] - root[R_PHI, l]) + p[P_ETA, l] * (y[n, l] - root[R_PHID, l]))
        w16_[0, l] -= mom
    for j in range(1, n):
        for l in range(lanes):
            mom = p[P_K, l] * ((y[j, l] - y[j - 1, l]) + p[P_ETA, l] * (y[n + j, l] - y[n + j - 1, l]))
            w16_[j, l] -= mom
            w16_[j - 1, l] += mom


@numba.njit(cache=True, fastmath=FASTMATH)
def mass_inward_lanes(n, w, rc, rs, x, acc):
    """chain._mass_inward for every lane (x (n, L) the right-hand side; acc's rows 0..4 scratch)."""
    _mass_inward_lanes_rows(n, rc, rs, x, acc, w[W_L], w[rs], w[rc], w[W_M], w[W_MA], w[W_J], w[W_FAC], w[W_FAC + 1],
                            w[W_FAC + 2], w[W_FAC + 3])


@_LANE_JIT
def _mass_inward_lanes_rows(n, rc, rs, x, acc, w0_, w1_, w2_, w3_, w4_, w5_, w6_, w7_, w8_, w9_):
    """mass_inward_lanes on w's rows as separate arrays (W_L, rs, rc, W_M, W_MA, W_J, W_FAC, W_FAC + 1, W_FAC + 2, W_FAC
    + 3): no two alias."""
    lanes = x.shape[1]
    for q in range(5):
        for l in range(lanes):
            acc[q, l] = 0.0
    for j in range(n - 1, -1, -1):
        for l in range(lanes):
            fxx = acc[0, l]
            fxz = acc[1, l]
            fzz = acc[2, l]
            bx = acc[3, l]
            bz = acc[4, l]
            lj = w0_[j, l]
            nx = -w1_[j, l]
            nz = -w2_[j, l]
            mj = w3_[j, l]
            maj = w4_[j, l]
            half = 0.5 * lj * (mj + maj)
            phnx = fxx * nx + fxz * nz
            phnz = fxz * nx + fzz * nz
            ex = lj * phnx + half * nx
            ez = lj * phnz + half * nz
            inv = 1.0 / (lj * lj * (nx * phnx + nz * phnz + 0.25 * (mj + maj)) + w5_[j, l])
            r = x[j, l] - lj * (nx * bx + nz * bz)
            w6_[j, l] = ex
            w7_[j, l] = ez
            w8_[j, l] = inv
            w9_[j, l] = r
            gx = ex * inv
            gz = ez * inv
            acc[0, l] = fxx + mj + maj * nx * nx - gx * ex
            acc[1, l] = fxz + maj * nx * nz - gx * ez
            acc[2, l] = fzz + mj + maj * nz * nz - gz * ez
            ri = r * inv
            acc[3, l] = bx + ex * ri
            acc[4, l] = bz + ez * ri


@numba.njit(cache=True, fastmath=FASTMATH)
def mass_outward_lanes(n, w, rc, rs, x, acc):
    """The outward pass of chain._mass_solve for every lane, after mass_inward_lanes."""
    _mass_outward_lanes_rows(n, rc, rs, x, acc, w[W_FAC + 3], w[W_FAC], w[W_FAC + 1], w[W_FAC + 2], w[W_L], w[rs],
                             w[rc])


@_LANE_JIT
def _mass_outward_lanes_rows(n, rc, rs, x, acc, w0_, w1_, w2_, w3_, w4_, w5_, w6_):
    """mass_outward_lanes on w's rows as separate arrays (W_FAC + 3, W_FAC, W_FAC + 1, W_FAC + 2, W_L, rs, rc): no two
    alias."""
    lanes = x.shape[1]
    for l in range(lanes):
        acc[0, l] = 0.0
        acc[1, l] = 0.0
    for j in range(n):
        for l in range(lanes):
            a = (w0_[j, l] - (w1_[j, l] * acc[0, l] + w2_[j, l] * acc[1, l])) \
                * w3_[j, l]
            x[j, l] = a
            lj = w4_[j, l]
            acc[0, l] -= lj * w5_[j, l] * a
            acc[1, l] -= lj * w6_[j, l] * a


@numba.njit(cache=True, fastmath=FASTMATH)
def mass_solve_lanes(n, w, rc, rs, x, acc):
    """chain._mass_solve for every lane: x (n, L) in place."""
    mass_inward_lanes(n, w, rc, rs, x, acc)
    mass_outward_lanes(n, w, rc, rs, x, acc)


@numba.njit(cache=True, fastmath=FASTMATH)
def rhs_lanes(seg, tloc, y, p, n, dy, out, w, acc, root):
    """chain.rhs for every lane: dy (nstate, L) at y (nstate, L), outputs into out (N_OUT, L);
    w[W_QF] keeps the generalised forces, w[W_Q] the accelerations (as chain.rhs leaves them)."""
    generalised_forces_lanes(seg, tloc, y, p, n, w, acc, root)
    copy_rows(w[W_Q], w[W_QF], n)
    mass_inward_lanes(n, w, W_C, W_S, w[W_QF], acc)
    rhs_outward_lanes(y, p, n, dy, out, w, acc, root)


@_LANE_JIT
def copy_rows(src, dst, rows):
    """dst[:rows] = src[:rows] ((rows, L) arrays that do not overlap)."""
    lanes = src.shape[1]
    for j in range(rows):
        for l in range(lanes):
            dst[j, l] = src[j, l]


@numba.njit(cache=True, fastmath=FASTMATH)
def rhs_outward_lanes(y, p, n, dy, out, w, acc, root):
    """The outward pass of chain.rhs (accelerations, root force and torque) and dy, out."""
    _rhs_outward_lanes_rows(y, p, n, dy, out, acc, root, w[W_S], w[W_C], w[W_L], w[W_FAC + 3], w[W_FAC], w[W_FAC + 1],
                            w[W_FAC + 2], w[W_Q], w[W_BX], w[W_BZ], w[W_M], w[W_MA], w[W_FX], w[W_FZ], w[W_CX], w[W_CZ],
                            w[W_J], w[W_TAU])


@_LANE_JIT
def _rhs_outward_lanes_rows(y, p, n, dy, out, acc, root, w0_, w1_, w2_, w3_, w4_, w5_, w6_, w7_, w8_, w9_, w10_, w11_,
                            w12_, w13_, w14_, w15_, w16_, w17_):
    """rhs_outward_lanes on w's rows as separate arrays (W_S, W_C, W_L, W_FAC + 3, W_FAC, W_FAC + 1, W_FAC + 2, W_Q,
    W_BX, W_BZ, W_M, W_MA, W_FX, W_FZ, W_CX, W_CZ, W_J, W_TAU): no two alias."""
    lanes = y.shape[1]
    for l in range(lanes):
        lr = root[R_LR, l]
        mr = root[R_MR, l]
        mar = root[R_MAR, l]
        gx = mr * root[R_RAX, l] + mar * root[R_RNA, l] * root[R_NNX, l] - root[R_RFX, l]
        gz = mr * root[R_RAZ, l] + mar * root[R_RNA, l] * root[R_NNZ, l] - root[R_RFZ, l]
        rcx = 0.5 * lr * root[R_ENX, l]
        rcz = 0.5 * lr * root[R_ENZ, l]
        acc[5, l] = -gx  # fx_root
        acc[6, l] = -gz  # fz_root
        acc[7, l] = -(rcx * gz - rcz * gx) + ((mr + mar) * lr * lr / 12.0) * root[R_PHIDD, l] - root[R_RTAU, l]
        acc[0, l] = 0.0  # ax_acc
        acc[1, l] = 0.0  # az_acc
    for i in range(n):
        for l in range(lanes):
            nx = -w0_[i, l]
            nz = -w1_[i, l]
            li = w2_[i, l]
            ax_acc = acc[0, l]
            az_acc = acc[1, l]
            a = (w3_[i, l] - (w4_[i, l] * ax_acc + w5_[i, l] * az_acc)) * w6_[i, l]
            w7_[i, l] = a
            ax = ax_acc + 0.5 * li * a * nx + w8_[i, l]
            az = az_acc + 0.5 * li * a * nz + w9_[i, l]
            na = ax * nx + az * nz
            gx = w10_[i, l] * ax + w11_[i, l] * na * nx - w12_[i, l]
            gz = w10_[i, l] * az + w11_[i, l] * na * nz - w13_[i, l]
            acc[5, l] -= gx
            acc[6, l] -= gz
            acc[7, l] += -(w14_[i, l] * gz - w15_[i, l] * gx) + w16_[i, l] * a - w17_[i, l]
            acc[0, l] = ax_acc + li * a * nx
            acc[1, l] = az_acc + li * a * nz
    for i in range(n):
        for l in range(lanes):
            dy[i, l] = y[n + i, l]
            dy[n + i, l] = w7_[i, l]
    for l in range(lanes):
        thrust = acc[6, l] + p[P_WNET, l] * p[P_UP_Z, l] * n
        phid = root[R_PHID, l]
        dy[2 * n, l] = thrust
        dy[2 * n + 1, l] = acc[7, l] * phid
        out[OUT_FX, l] = acc[5, l]
        out[OUT_FZ, l] = acc[6, l]
        out[OUT_THRUST, l] = thrust
        out[OUT_TORQUE, l] = acc[7, l]
        out[OUT_ANGLE, l] = root[R_PHI, l]
        out[OUT_RATE, l] = phid


@numba.njit(cache=True, fastmath=FASTMATH)
def chain_factor_lanes(n, w, rc, rs, kappa, fac, acc):
    """chain.chain_factor for every lane, kappa (L,) per lane; factor into w's rows fac.."""
    _chain_factor_lanes_rows(n, rc, rs, kappa, fac, acc, w[W_L], w[rs], w[rc], w[W_M], w[W_MA], w[W_J], w[fac],
                             w[fac + 1], w[fac + 2], w[fac + 3], w[fac + 4])


@_LANE_JIT
def _chain_factor_lanes_rows(n, rc, rs, kappa, fac, acc, w0_, w1_, w2_, w3_, w4_, w5_, w6_, w7_, w8_, w9_, w10_):
    """chain_factor_lanes on w's rows as separate arrays (W_L, rs, rc, W_M, W_MA, W_J, fac, fac + 1, fac + 2, fac + 3,
    fac + 4): no two alias."""
    lanes = kappa.shape[0]
    for q in range(9):
        for l in range(lanes):
            acc[q, l] = 0.0
    for j in range(n - 1, -1, -1):
        for l in range(lanes):
            fxx = acc[0, l]
            fxz = acc[1, l]
            fzx = acc[2, l]
            fzz = acc[3, l]
            psx = acc[4, l]
            psz = acc[5, l]
            zx = acc[6, l]
            zz = acc[7, l]
            chi = acc[8, l]
            kap = kappa[l]
            lj = w0_[j, l]
            nx = -w1_[j, l]
            nz = -w2_[j, l]
            mj = w3_[j, l]
            maj = w4_[j, l]
            half = 0.5 * lj * (mj + maj)
            phnx = fxx * nx + fxz * nz
            phnz = fzx * nx + fzz * nz
            nphx = nx * fxx + nz * fzx
            nphz = nx * fxz + nz * fzz
            ex = lj * nphx + half * nx - zx
            ez = lj * nphz + half * nz - zz
            d = (lj * lj * (nx * phnx + nz * phnz) + lj * (nx * psx + nz * psz) + 0.25 * lj * lj * (mj + maj)
                 + w5_[j, l] + kap - lj * (zx * nx + zz * nz) - chi)
            fx = half * nx + lj * phnx + psx
            fz = half * nz + lj * phnz + psz
            inv = 1.0 / d
            w6_[j, l] = ex
            w7_[j, l] = ez
            w8_[j, l] = inv
            w9_[j, l] = fx
            w10_[j, l] = fz
            gx = fx * inv
            gz = fz * inv
            acc[0, l] = fxx + mj + maj * nx * nx - gx * ex
            acc[1, l] = fxz + maj * nx * nz - gx * ez
            acc[2, l] = fzx + maj * nz * nx - gz * ex
            acc[3, l] = fzz + mj + maj * nz * nz - gz * ez
            acc[4, l] = kap * gx
            acc[5, l] = kap * gz
            ki = kap * inv
            acc[6, l] = -ki * ex
            acc[7, l] = -ki * ez
            acc[8, l] = kap * (ki - 1.0)


@numba.njit(cache=True, fastmath=FASTMATH)
def w_solve_lanes(n, s, inv_s2, kappa, p, r, w, tmp, acc):
    """rosenbrock.w_solve for every lane: r (nstate, L) in place; per lane (L,) s = 1 / (h gamma),
    inv_s2 = 1 / s^2 and kappa = (1 + eta s) k / s^2; the factor of chain_factor_lanes in w's
    rows W_SFAC..; tmp (n, L) scratch."""
    _w_solve_lanes_rows(n, s, inv_s2, kappa, p, r, tmp, acc, w[W_L], w[W_S0], w[W_C0], w[W_FAC], w[W_FAC + 1], w[W_M],
                        w[W_MA], w[W_J], w[W_SFAC + 2], w[W_SFAC + 3], w[W_SFAC + 4], w[W_SFAC], w[W_SFAC + 1])


@_LANE_JIT
def _w_solve_lanes_rows(n, s, inv_s2, kappa, p, r, tmp, acc, w0_, w1_, w2_, w3_, w4_, w5_, w6_, w7_, w8_, w9_, w10_,
                        w11_, w12_):
    """w_solve_lanes on w's rows as separate arrays (W_L, W_S0, W_C0, W_FAC, W_FAC + 1, W_M, W_MA, W_J, W_SFAC + 2,
    W_SFAC + 3, W_SFAC + 4, W_SFAC, W_SFAC + 1): no two alias."""
    nstate = r.shape[0]
    lanes = r.shape[1]
    for l in range(lanes):
        acc[0, l] = 0.0
        acc[1, l] = 0.0
    for j in range(n):
        for l in range(lanes):
            lj = w0_[j, l]
            nx = -w1_[j, l]
            nz = -w2_[j, l]
            v = r[n + j, l]
            w3_[j, l] = acc[0, l] + 0.5 * lj * nx * v
            w4_[j, l] = acc[1, l] + 0.5 * lj * nz * v
            acc[0, l] += lj * nx * v
            acc[1, l] += lj * nz * v
    for q in range(5):
        for l in range(lanes):
            acc[q, l] = 0.0  # px, pz, bx, bz, gam
    for j in range(n - 1, -1, -1):
        for l in range(lanes):
            si = s[l]
            k = p[P_K, l]
            lj = w0_[j, l]
            nx = -w1_[j, l]
            nz = -w2_[j, l]
            mj = w5_[j, l]
            maj = w6_[j, l]
            ax = w3_[j, l]
            az = w4_[j, l]
            na = nx * ax + nz * az
            m_r = lj * (nx * acc[0, l] + nz * acc[1, l]) + 0.5 * lj * (mj + maj) * na + w7_[j, l] * r[n + j, l]
            acc[0, l] += mj * ax + maj * na * nx
            acc[1, l] += mj * az + maj * na * nz
            spring = r[j, l] - (r[j - 1, l] if j > 0 else 0.0)
            if j < n - 1:
                spring -= r[j + 1, l] - r[j, l]
            x = (si * m_r - k * spring) * inv_s2[l]
            rr = x - lj * (nx * acc[2, l] + nz * acc[3, l]) + acc[4, l]
            tmp[j, l] = rr
            ri = rr * w8_[j, l]
            acc[2, l] += w9_[j, l] * ri
            acc[3, l] += w10_[j, l] * ri
            acc[4, l] = kappa[l] * ri
    for l in range(lanes):
        acc[0, l] = 0.0
        acc[1, l] = 0.0
        acc[2, l] = 0.0  # prev
    for j in range(n):
        for l in range(lanes):
            si = s[l]
            a = (tmp[j, l] - (w11_[j, l] * acc[0, l] + w12_[j, l] * acc[1, l]) + kappa[l] * acc[2, l]) \
                * w8_[j, l]
            acc[2, l] = a
            lj = w0_[j, l]
            acc[0, l] -= lj * w1_[j, l] * a
            acc[1, l] -= lj * w2_[j, l] * a
            r[j, l] = (r[j, l] + a) / si
            r[n + j, l] = a
    for q in range(2 * n, nstate):
        for l in range(lanes):
            r[q, l] = r[q, l] / s[l]

