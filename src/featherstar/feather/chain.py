"""Compiled dynamics of the feather chain: its right-hand side for one design.

Model (see docs/feather.md). The feather of N elements of length l_e is split at the middle of
each element by a rotational spring k = EI / l_e ("spring in the middle of each element"): a
rigid root half-element clamped to the actuator (angle phi), N - 1 full-length bodies and a
half-length tip body. Each spring carries the curvature of the element around it, so the chain is
the midpoint rule of beam theory: O(1/N^2) convergence and 0.5 % tip sag at N = 10 (the layout
with joints at element ends and a 2EI/l_e clamp spring is the trapezoid rule, 1.0 %).

Generalised coordinates are the absolute body angles theta_i (positive turns the tip down; body
direction e_i = (cos, -sin), normal n_i = (-sin, -cos) in the (x, z) plane, z up). The root
half-element's motion (angle phi, rate, acceleration) is prescribed. Per body: plastic mass m_i
and rotary inertia m_i L_i^2/12; added mass m_a,i = rho_f pi (w/2)^2 L_i on the normal
acceleration only, with its rotary part m_a,i L_i^2/12, both in the mass matrix; the normal
acceleration is that of the body-frame normal velocity, d(v.n)/dt = a.n - theta' (v.e), whose
second part is a velocity force (the fluid's force then does work -d/dt(m_a V_n^2/2)); net weight
(rho_s - rho_f) V_i g; quadratic drag, normal at two Gauss points along the body (so a rotating
body feels a drag moment) and longitudinal at its centre. In a stream (row field ``inflow``, U:
the water moves at -U along z, against the thrust) drag and added mass act on the velocity
relative to the water; the stream being uniform and steady, nothing else changes.

Equations: M(theta) theta'' = Q with M_jk = sum_i B_ij B_ik n_j^T G_i n_k + delta_jk J_j,
G_i = m_i I + m_a,i n_i n_i^T, B_ij = L_j (j < i), L_i / 2 (j = i); solved in O(N) by the
chain's articulated-inertia recursion (``chain_solve``; ``mass_matrix`` assembles the dense M in
O(N^2) from suffix sums, for the tests and as the recursion's check). The root force (of the feather on its clamp) is
sum_i (F_i - G_i a_i) over all bodies including the root half-element, and the actuator torque
follows from the angular-momentum balance of the whole feather about the pivot.

The parameter row and the state are laid out in ``featherstar.feather.layout``; the drag of each
body comes from ``featherstar.hydro.drag_kernel``; ``featherstar.feather.kernel`` steps it.
"""

from __future__ import annotations

import math

import numba

from featherstar.feather.layout import (
    OUT_ANGLE, OUT_FX, OUT_FZ, OUT_RATE, OUT_THRUST, OUT_TORQUE, P_AMP, P_BW, P_CENT_XX, P_CENT_XZ, P_CENT_ZZ, P_CN0,
    P_CN1, P_CT0, P_CT1, P_DKIND, P_ETA, P_FALL, P_FRAME_ACC, P_FRAME_ACC_X, P_INFLOW, P_INFLOW_X, P_K, P_LE, P_M, P_MA,
    P_NU, P_RHO, P_RISE, P_SERVO, P_SHAPE, P_SPIN, P_SPIN_ACC, P_TSTALL, P_UP_X, P_UP_Z, P_W0, P_WIDTH, P_WNET,
    SERVO_ON,
)
from featherstar.hydro.drag_kernel import KIND_POWER_LAW, element_drag, power_law_speed_coefficient
from featherstar.integrate.fastmath import FASTMATH
from featherstar.integrate.sincos import sincos
from featherstar.stroke.compiled import segment_angle_rate_acc

# Work-array rows (w has shape (N_WORK, n)): per-body constants, then per-evaluation scratch.
W_L, W_M, W_MA, W_J, W_WN = range(5)
W_C, W_S, W_Q, W_RX, W_RZ, W_FX, W_FZ, W_BX, W_BZ, W_TAU, W_CX, W_CZ = range(5, 17)
#: The generalised forces Q before the mass solve (rhs leaves them here; the Rosenbrock step's
#: time derivative uses them).
W_QF = 17
#: Per-body rows of an O(n) solve's factor (``chain_factor``): e (x, z), 1 / D, f (x, z); the
#: right-hand side's own solve uses W_FAC.., a Rosenbrock step's stage matrix W_SFAC.. (kept
#: through the step's stages); W_R: the right-hand side r of one solve.
W_FAC = 18
W_R = 23
#: cos, sin of the body angles at a Rosenbrock step's start (its M0; ``featherstar.feather.rosenbrock``).
W_C0, W_S0 = range(24, 26)
W_SFAC = 26
N_WORK = 31


@numba.njit(cache=True, fastmath=FASTMATH)
def body_constants(p, n, w):
    """Fill w's per-body rows: lengths [m], masses, added masses [kg], inertia [kg m^2], weights [N].

    Bodies 0..n-2 are full elements; body n-1 is the half-length tip (the root half-element is
    clamped to the actuator and handled separately).
    """
    le = p[P_LE]
    for i in range(n):
        f = 0.5 if i == n - 1 else 1.0
        w[W_L, i] = f * le
        w[W_M, i] = f * p[P_M]
        w[W_MA, i] = f * p[P_MA]
        w[W_J, i] = (w[W_M, i] + w[W_MA, i]) * w[W_L, i] ** 2 / 12.0
        w[W_WN, i] = f * p[P_WNET]


@numba.njit(cache=True, fastmath=FASTMATH)
def root_motion(seg, tloc, y, p, n):
    """Root angle [rad], rate [rad/s] and acceleration [rad/s^2]: the stroke, or the servo's output."""
    cmd, cmd_rate, cmd_acc = segment_angle_rate_acc(seg, tloc, p[P_RISE], p[P_FALL], p[P_AMP], int(p[P_SHAPE]))
    if p[P_SERVO] != SERVO_ON:
        return cmd, cmd_rate, cmd_acc
    phi = y[2 * n]
    desired = p[P_BW] * (cmd - phi)
    # Load on the servo: the elastic moment of the first spring (see ServoModel).
    load = p[P_K] * (phi - y[0])
    opposing = load if desired >= 0.0 else -load
    avail = p[P_W0] * (1.0 - max(opposing, 0.0) / p[P_TSTALL])
    if avail < 0.0:
        avail = 0.0
    if desired > avail:
        return phi, avail, 0.0
    if desired < -avail:
        return phi, -avail, 0.0
    return phi, desired, p[P_BW] * (cmd_rate - desired)


@numba.njit(cache=True, fastmath=FASTMATH)
def project_forces(n, w, with_moments):
    """w[W_Q] = generalised forces of the body forces w[W_RX], w[W_RZ] (suffix sums over the
    outer bodies), plus the bodies' own moments w[W_TAU] when ``with_moments``."""
    sx = 0.0
    sz = 0.0
    for j in range(n - 1, -1, -1):
        lj = w[W_L, j]
        rx = 0.5 * lj * w[W_RX, j] + lj * sx
        rz = 0.5 * lj * w[W_RZ, j] + lj * sz
        w[W_Q, j] = -w[W_S, j] * rx - w[W_C, j] * rz + (w[W_TAU, j] if with_moments else 0.0)
        sx += w[W_RX, j]
        sz += w[W_RZ, j]


@numba.njit(cache=True, fastmath=FASTMATH)
def mass_solve(n, w, wm):
    """Solve M(theta) x = w[W_Q] in place (w[W_C], w[W_S] hold cos, sin of the body angles), in
    O(n) (``chain_solve``); wm (n, n) is not used (kept for the dense form's callers)."""
    chain_solve(n, w, W_C, W_S, w[W_Q], 0.0)


@numba.njit(cache=True, fastmath=FASTMATH)
def chain_solve(n, w, rc, rs, x, kappa):
    """Solve (M(theta) + kappa K / k) a = x (n,) in place in O(n), K / k the springs' pattern
    (2 on the diagonal, 1 at the tip, -1 beside it); theta's cos, sin in rows rc, rs of w.

    kappa = 0 is the mass solve of the right-hand side; kappa > 0 the Rosenbrock stage matrix
    S / s^2. The chain's articulated-inertia recursion: with a_i = sum_k B_ik n_k a_k the
    acceleration of body i's centre, p_j that of body j's pin (p_0 = 0: the root's own motion is
    in the right-hand side), P_j = sum_{i > j} G_i a_i the inertial force of the bodies beyond j
    and T_j = kappa (a_j - a_{j-1}) the spring term of joint j (a_{-1} = 0, T_n = 0), row j reads

        L_j n_j . P_j + (L_j / 2)(m_j + ma_j) n_j . a_j + J_j a_j + T_j - T_{j+1} = x_j

    (G n = (m + ma) n for the unit normal n). From the tip inwards the bodies beyond joint j
    answer affinely to (p_j, a_{j-1}): P_{j-1} = Phi_j p_j + psi_j a_{j-1} + beta_j and
    T_j = zeta_j . p_j + chi_j a_{j-1} + gamma_j (all 0 beyond the tip). Eliminating a_j:
    a_j = (r_j - e_j . p_j + kappa a_{j-1}) / D_j with e_j = L_j Phi' n_j + (L_j/2)(m+ma) n_j - zeta',
    D_j = L_j^2 n.Phi' n + L_j n.psi' + L_j^2 (m+ma)/4 + J_j + kappa - L_j zeta'.n - chi',
    r_j = x_j - L_j n.beta' + gamma' (' = of joint j+1); then with
    f_j = (L_j/2)(m+ma) n_j + L_j Phi' n_j + psi': Phi_j = G_j + Phi' - f_j e_j^T / D_j,
    psi_j = kappa f_j / D_j, beta_j = beta' + f_j r_j / D_j, zeta_j = -kappa e_j / D_j,
    chi_j = kappa (kappa / D_j - 1), gamma_j = kappa r_j / D_j; outwards p_{j+1} = p_j + L_j n_j a_j.
    Equal to a dense solve to round-off (tests/feather/test_numpy_cross_check.py).
    """
    if kappa == 0.0:
        _mass_solve(n, w, rc, rs, x)
        return
    chain_factor(n, w, rc, rs, kappa, W_FAC)
    chain_apply(n, w, rc, rs, x, kappa, W_FAC)


@numba.njit(cache=True, fastmath=FASTMATH, inline="always")
def body_frame(w, rc, rs, j):
    """Body j's length [m], unit normal (x, z) (cos, sin of its angle in w's rows rc, rs) and its
    plastic and added masses [kg]: what each pass of the chain's recursions reads per body."""
    return w[W_L, j], -w[rs, j], -w[rc, j], w[W_M, j], w[W_MA, j]


@numba.njit(cache=True, fastmath=FASTMATH)
def _mass_solve(n, w, rc, rs, x):
    """``chain_solve`` at kappa = 0 (the mass matrix alone), in two passes: without springs psi,
    zeta, chi vanish, f_j = e_j and Phi stays symmetric, so the factor and beta are formed in one
    inward pass (``_mass_inward``) and the accelerations in one outward pass (about 40 % of the
    right-hand side's cost before)."""
    _mass_inward(n, w, rc, rs, x)
    apx = 0.0
    apz = 0.0
    for j in range(n):
        acc = (w[W_FAC + 3, j] - (w[W_FAC, j] * apx + w[W_FAC + 1, j] * apz)) * w[W_FAC + 2, j]
        x[j] = acc
        lj = w[W_L, j]
        apx -= lj * w[rs, j] * acc
        apz -= lj * w[rc, j] * acc


@numba.njit(cache=True, fastmath=FASTMATH)
def _mass_inward(n, w, rc, rs, x):
    """The inward pass of ``_mass_solve``: e_j, 1 / D_j and r_j into w's rows W_FAC .. W_FAC + 3;
    then body j's acceleration is (r_j - e_j . p_j) / D_j, p_j its pin's (outwards from p_0 = 0)."""
    fxx = 0.0  # Phi, symmetric
    fxz = 0.0
    fzz = 0.0
    bx = 0.0
    bz = 0.0
    for j in range(n - 1, -1, -1):
        lj, nx, nz, mj, maj = body_frame(w, rc, rs, j)
        half = 0.5 * lj * (mj + maj)
        phnx = fxx * nx + fxz * nz  # Phi n
        phnz = fxz * nx + fzz * nz
        ex = lj * phnx + half * nx
        ez = lj * phnz + half * nz
        inv = 1.0 / (lj * lj * (nx * phnx + nz * phnz + 0.25 * (mj + maj)) + w[W_J, j])
        r = x[j] - lj * (nx * bx + nz * bz)
        w[W_FAC, j] = ex
        w[W_FAC + 1, j] = ez
        w[W_FAC + 2, j] = inv
        w[W_FAC + 3, j] = r
        gx = ex * inv
        gz = ez * inv
        fxx += mj + maj * nx * nx - gx * ex
        fxz += maj * nx * nz - gx * ez
        fzz += mj + maj * nz * nz - gz * ez
        ri = r * inv
        bx += ex * ri
        bz += ez * ri


@numba.njit(cache=True, fastmath=FASTMATH)
def chain_factor(n, w, rc, rs, kappa, fac):
    """The part of ``chain_solve`` that does not depend on its right-hand side (Phi, psi, zeta,
    chi inwards): e_j, 1 / D_j, f_j into w's rows fac .. fac + 4, for ``chain_apply``."""
    fxx = 0.0  # Phi (not assumed symmetric)
    fxz = 0.0
    fzx = 0.0
    fzz = 0.0
    psx = 0.0
    psz = 0.0
    zx = 0.0
    zz = 0.0
    chi = 0.0
    for j in range(n - 1, -1, -1):
        lj, nx, nz, mj, maj = body_frame(w, rc, rs, j)
        half = 0.5 * lj * (mj + maj)
        phnx = fxx * nx + fxz * nz  # Phi n
        phnz = fzx * nx + fzz * nz
        nphx = nx * fxx + nz * fzx  # n^T Phi
        nphz = nx * fxz + nz * fzz
        ex = lj * nphx + half * nx - zx
        ez = lj * nphz + half * nz - zz
        d = (lj * lj * (nx * phnx + nz * phnz) + lj * (nx * psx + nz * psz) + 0.25 * lj * lj * (mj + maj)
             + w[W_J, j] + kappa - lj * (zx * nx + zz * nz) - chi)
        fx = half * nx + lj * phnx + psx
        fz = half * nz + lj * phnz + psz
        inv = 1.0 / d
        w[fac, j] = ex
        w[fac + 1, j] = ez
        w[fac + 2, j] = inv
        w[fac + 3, j] = fx
        w[fac + 4, j] = fz
        gx = fx * inv
        gz = fz * inv
        fxx += mj + maj * nx * nx - gx * ex
        fxz += maj * nx * nz - gx * ez
        fzx += maj * nz * nx - gz * ex
        fzz += mj + maj * nz * nz - gz * ez
        psx = kappa * gx
        psz = kappa * gz
        ki = kappa * inv
        zx = -ki * ex
        zz = -ki * ez
        chi = kappa * (ki - 1.0)


@numba.njit(cache=True, fastmath=FASTMATH)
def chain_apply(n, w, rc, rs, x, kappa, fac):
    """Solve in place with the factor ``chain_factor`` left in rows fac .. fac + 4 (the same
    angles and kappa): beta, gamma inwards, then the accelerations outwards."""
    bx = 0.0
    bz = 0.0
    gam = 0.0
    for j in range(n - 1, -1, -1):
        lj = w[W_L, j]
        r = x[j] - lj * (-w[rs, j] * bx - w[rc, j] * bz) + gam
        w[W_R, j] = r
        ri = r * w[fac + 2, j]
        bx += w[fac + 3, j] * ri
        bz += w[fac + 4, j] * ri
        gam = kappa * ri
    apx = 0.0
    apz = 0.0
    prev = 0.0
    for j in range(n):
        acc = (w[W_R, j] - (w[fac, j] * apx + w[fac + 1, j] * apz) + kappa * prev) * w[fac + 2, j]
        x[j] = acc
        prev = acc
        lj = w[W_L, j]
        apx -= lj * w[rs, j] * acc
        apz -= lj * w[rc, j] * acc


@numba.njit(cache=True, fastmath=FASTMATH)
def mass_matrix(n, w, wm):
    """wm (n, n) = M(theta) [kg m^2] (w[W_C], w[W_S] hold cos, sin of the body angles)."""
    # Mass matrix in O(n^2) from suffix sums over the outer bodies i > k.
    sm = 0.0
    sma = 0.0
    sc = 0.0
    ss = 0.0
    for kk in range(n - 1, -1, -1):
        lk = w[W_L, kk]
        ck = w[W_C, kk]
        sk = w[W_S, kk]
        mk = w[W_M, kk]
        mak = w[W_MA, kk]
        wm[kk, kk] = lk * lk * (0.25 * (mk + mak) + sm
                                + 0.5 * (sma + sc * (ck * ck - sk * sk) + ss * (2.0 * sk * ck))) + w[W_J, kk]
        for j in range(kk):
            cj = w[W_C, j]
            sj = w[W_S, j]
            djk = cj * ck + sj * sk
            ljk = w[W_L, j] * lk
            v = ljk * (djk * (0.5 * (mk + mak) + sm)
                       + 0.5 * (sma * djk + sc * (cj * ck - sj * sk) + ss * (sj * ck + cj * sk)))
            wm[j, kk] = v
            wm[kk, j] = v
        sm += mk
        sma += mak
        sc += mak * (ck * ck - sk * sk)
        ss += mak * 2.0 * sk * ck


@numba.njit(cache=True, fastmath=FASTMATH)
def rhs(seg, tloc, y, p, table, n, dy, out, w, wm):
    """Time derivative dy of state y at time tloc [s] into stroke segment seg (0 rise, 1 hold,
    2 fall, 3 hold) for parameter row p; fills out (N_OUT,).

    w: (N_WORK, n) work array whose per-body rows were filled by body_constants; wm: (n, n),
    not used (kept for the callers' signature). On return w[W_QF] holds the generalised forces
    and w[W_Q] the angular accelerations.
    """
    (phi, phid, phidd, lr, mr, mar, enx, enz, nnx, nnz, rax, raz, rna, rfx, rfz,
     rtau) = generalised_forces(seg, tloc, y, p, table, n, w)
    for j in range(n):
        w[W_QF, j] = w[W_Q, j]
    _mass_inward(n, w, W_C, W_S, w[W_Q])

    # The mass solve's outward pass (``_mass_solve``), and with it the root force sum (F - G a)
    # and the pivot's angular-momentum balance, root half-element first.
    gx = mr * rax + mar * rna * nnx - rfx
    gz = mr * raz + mar * rna * nnz - rfz
    fx_root = -gx
    fz_root = -gz
    rcx = 0.5 * lr * enx
    rcz = 0.5 * lr * enz
    torque = -(rcx * gz - rcz * gx) + ((mr + mar) * lr * lr / 12.0) * phidd - rtau
    ax_acc = 0.0
    az_acc = 0.0
    for i in range(n):
        nx = -w[W_S, i]
        nz = -w[W_C, i]
        li = w[W_L, i]
        acc = (w[W_FAC + 3, i] - (w[W_FAC, i] * ax_acc + w[W_FAC + 1, i] * az_acc)) * w[W_FAC + 2, i]
        w[W_Q, i] = acc
        ax = ax_acc + 0.5 * li * acc * nx + w[W_BX, i]
        az = az_acc + 0.5 * li * acc * nz + w[W_BZ, i]
        na = ax * nx + az * nz
        gx = w[W_M, i] * ax + w[W_MA, i] * na * nx - w[W_FX, i]
        gz = w[W_M, i] * az + w[W_MA, i] * na * nz - w[W_FZ, i]
        fx_root -= gx
        fz_root -= gz
        torque += -(w[W_CX, i] * gz - w[W_CZ, i] * gx) + w[W_J, i] * acc - w[W_TAU, i]
        ax_acc += li * acc * nx
        az_acc += li * acc * nz

    thrust = fz_root + p[P_WNET] * p[P_UP_Z] * n  # root half + (n - 1) full + tip half = n elements
    for i in range(n):
        dy[i] = y[n + i]
        dy[n + i] = w[W_Q, i]
    base = 2 * n
    if p[P_SERVO] == SERVO_ON:
        dy[base] = phid
        base += 1
    dy[base] = thrust
    dy[base + 1] = torque * phid

    out[OUT_FX] = fx_root
    out[OUT_FZ] = fz_root
    out[OUT_THRUST] = thrust
    out[OUT_TORQUE] = torque
    out[OUT_ANGLE] = phi
    out[OUT_RATE] = phid


@numba.njit(cache=True, fastmath=FASTMATH)
def generalised_forces(seg, tloc, y, p, table, n, w):
    """The generalised forces Q (n,) into w[W_Q] at state y, time tloc into segment seg, with
    the per-body rows rhs needs after the mass solve; returns the root half-element's motion and
    loads (phi, phid, phidd, lr, mr, mar, enx, enz, nnx, nnz, rax, raz, rna, rfx, rfz, rtau)."""
    le = p[P_LE]
    k = p[P_K]
    eta = p[P_ETA]
    rho = p[P_RHO]
    width = p[P_WIDTH]
    nu = p[P_NU]
    dkind = int(p[P_DKIND])
    re_per_speed = width / nu
    cn0, ct0 = p[P_CN0], p[P_CT0]
    if dkind == KIND_POWER_LAW:
        cn1 = power_law_speed_coefficient(p[P_CN1], re_per_speed)
        ct1 = power_law_speed_coefficient(p[P_CT1], re_per_speed)
    else:
        cn1, ct1 = p[P_CN1], p[P_CT1]
    phi, phid, phidd = root_motion(seg, tloc, y, p, n)
    # The root's frame (the rig, or a swimming body: layout's frame fields) moves relative to the
    # water at (ux, uz) at the pivot and turns at spin about the plane's normal: a point at r in
    # the frame, moving at v in it, meets the water at v + (ux + spin r_z, uz - spin r_x), turns at
    # its own rate + spin, and its absolute acceleration is its acceleration in the frame plus
    # (ax, az) + A r + 2 spin (v_z, -v_x) (A: centripetal C plus the spin's rate). The angles stay
    # the frame's, so each body's rotary inertia also feels spin_acc. All 0 on a fixed rig.
    ux, uz = p[P_INFLOW_X], p[P_INFLOW]
    ax0, az0 = p[P_FRAME_ACC_X], p[P_FRAME_ACC]
    spin, spin_acc = p[P_SPIN], p[P_SPIN_ACC]
    axx, azz = p[P_CENT_XX], p[P_CENT_ZZ]
    axz = p[P_CENT_XZ] + spin_acc
    azx = p[P_CENT_XZ] - spin_acc
    upx, upz = p[P_UP_X], p[P_UP_Z]

    # Our polynomial sin and cos (``integrate.sincos``, within a few ulp of libm's) instead of two
    # libm calls per body: p*'s RK4 kernel took 10 % less (16.3 -> 14.7 ms of CPU at N = 10).
    for i in range(n):
        w[W_S, i], w[W_C, i] = sincos(y[i])

    # Root half-element: prescribed rotation about the pivot.
    lr = 0.5 * le
    mr = 0.5 * p[P_M]
    mar = 0.5 * p[P_MA]
    cphi = math.cos(phi)
    sphi = math.sin(phi)
    enx, enz, nnx, nnz = cphi, -sphi, -sphi, -cphi
    rcx = 0.5 * lr * enx
    rcz = 0.5 * lr * enz
    rvx = 0.5 * lr * phid * nnx
    rvz = 0.5 * lr * phid * nnz
    rax = 0.5 * lr * (phidd * nnx - phid * phid * enx) + ax0 + axx * rcx + axz * rcz + 2.0 * spin * rvz
    raz = 0.5 * lr * (phidd * nnz - phid * phid * enz) + az0 + azx * rcx + azz * rcz - 2.0 * spin * rvx
    rfx, rfz = -0.5 * p[P_WNET] * upx, -0.5 * p[P_WNET] * upz
    rwx = rvx + ux + spin * rcz
    rwz = rvz + uz - spin * rcx
    rtau = -((mr + mar) * lr * lr / 12.0) * spin_acc
    if rho > 0.0:
        dfx, dfz, dtau = element_drag(rwx, rwz, phid + spin, enx, enz, nnx, nnz, lr, rho, width * lr, re_per_speed,
                                      dkind, cn0, cn1, ct0, ct1, table)
        rfx += dfx
        rfz += dfz
        rtau += dtau
    # The added mass's velocity force m_a om V_t n (see the bodies below): a body turning about
    # the pivot has no tangential velocity of its own, so only the frame's is left.
    rvt = rwx * enx + rwz * enz
    rfx += mar * (phid + spin) * rvt * nnx
    rfz += mar * (phid + spin) * rvt * nnz
    rna = rax * nnx + raz * nnz
    # Running sums start at the first spring, the tip of the root half-element (motion in the frame).
    vx_acc = lr * phid * nnx
    vz_acc = lr * phid * nnz
    px_acc = lr * (phidd * nnx - phid * phid * enx)
    pz_acc = lr * (phidd * nnz - phid * phid * enz)
    cx_acc = lr * enx
    cz_acc = lr * enz

    for i in range(n):
        om = y[n + i]
        li = w[W_L, i]
        nx = -w[W_S, i]
        nz = -w[W_C, i]
        ex = w[W_C, i]
        ez = -w[W_S, i]
        cx = cx_acc + 0.5 * li * ex
        cz = cz_acc + 0.5 * li * ez
        vx = vx_acc + 0.5 * li * om * nx
        vz = vz_acc + 0.5 * li * om * nz
        bx = px_acc - 0.5 * li * om * om * ex + ax0 + axx * cx + axz * cz + 2.0 * spin * vz
        bz = pz_acc - 0.5 * li * om * om * ez + az0 + azx * cx + azz * cz - 2.0 * spin * vx
        wx = vx + ux + spin * cz
        wz = vz + uz - spin * cx
        fx = -w[W_WN, i] * upx
        fz = -w[W_WN, i] * upz
        tau = -w[W_J, i] * spin_acc
        if rho > 0.0:
            dfx, dfz, dtau = element_drag(wx, wz, om + spin, ex, ez, nx, nz, li, rho, width * li, re_per_speed,
                                          dkind, cn0, cn1, ct0, ct1, table)
            fx += dfx
            fz += dfz
            tau += dtau
        mi = w[W_M, i]
        mai = w[W_MA, i]
        # Added-mass force -m_a (dV_n/dt) n: the normal velocity's rate in the body's frame is
        # a.n + v.(dn/dt) = a.n - om V_t; the a.n part is in the mass matrix, this is the rest.
        # With it the fluid's force does work -d/dt(m_a V_n^2 / 2), so the chain conserves energy.
        # V is the velocity relative to the water (uniform and steady: the water's own
        # acceleration, and with it any Froude-Krylov force, is 0), om the body's absolute rate.
        vt = wx * ex + wz * ez
        fx += mai * (om + spin) * vt * nx
        fz += mai * (om + spin) * vt * nz
        nb = bx * nx + bz * nz
        w[W_RX, i] = fx - (mi * bx + mai * nb * nx)
        w[W_RZ, i] = fz - (mi * bz + mai * nb * nz)
        w[W_FX, i] = fx
        w[W_FZ, i] = fz
        w[W_BX, i] = bx
        w[W_BZ, i] = bz
        w[W_TAU, i] = tau
        w[W_CX, i] = cx
        w[W_CZ, i] = cz
        vx_acc += li * om * nx
        vz_acc += li * om * nz
        px_acc -= li * om * om * ex
        pz_acc -= li * om * om * ez
        cx_acc += li * ex
        cz_acc += li * ez

    # Generalised forces: external and velocity terms, then springs and dampers.
    project_forces(n, w, True)
    for j in range(n):
        if j == 0:
            mom = k * ((y[0] - phi) + eta * (y[n] - phid))
        else:
            mom = k * ((y[j] - y[j - 1]) + eta * (y[n + j] - y[n + j - 1]))
        w[W_Q, j] -= mom
        if j > 0:
            w[W_Q, j - 1] += mom
    return phi, phid, phidd, lr, mr, mar, enx, enz, nnx, nnz, rax, raz, rna, rfx, rfz, rtau
