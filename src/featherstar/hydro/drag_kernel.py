"""Compiled drag of a rigid feather element: the coefficient models' kernel form and the force.

A drag model (``featherstar.hydro.drag``) reduces, for one feather in one medium, to a kind code
and four numbers or a table (``KernelDrag``):

- KIND_POWER_LAW: C = c0 + c1 / sqrt(Re) (exact for the constant and flat-plate models);
- KIND_TABLE: a (2, TABLE_POINTS) table of [C_n, C_t] against log10(Re) on the uniform grid
  TABLE_LOG10_RE_MIN, + TABLE_LOG10_RE_STEP, ..., TABLE_LOG10_RE_MAX (linear interpolation,
  end values held outside it).

The Reynolds number of a velocity component U_c is Re = |U_c| w / nu (w the feather width [m],
nu the kinematic viscosity [m^2/s]); the force is F_c = -1/2 C_c rho A |U_c| U_c (SPEC part A).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from featherstar.hydro.drag_codes import (  # noqa: F401  (re-exported: kinds, table grid)
    KIND_POWER_LAW, KIND_TABLE, TABLE_LOG10_RE_MAX, TABLE_LOG10_RE_MIN, TABLE_LOG10_RE_STEP, TABLE_POINTS, table_grid,
)
from featherstar.integrate.fastmath import FASTMATH

#: Gauss points of the normal drag along an element, +-GAUSS x its length from its centre.
GAUSS = 0.5 / math.sqrt(3.0)


@numba.njit(cache=True, fastmath=FASTMATH)
def coefficient(re: float, kind: int, c0: float, c1: float, table: np.ndarray, row: int) -> float:
    """Drag coefficient at Reynolds number re >= 0: the power law (c0, c1) or row ``row`` of the
    (2, TABLE_POINTS) table (0 normal, 1 longitudinal), by ``kind``.

    Called, not inlined into numba's IR: ``element_drag`` reaches it 3 times, and the chain twice
    per element, so inlining copied it 6 times into ``generalised_forces`` (0.8-1.0 s of a first
    run's compile); the power law, the default, never calls it."""
    if kind == KIND_POWER_LAW:
        if c1 == 0.0 or re <= 0.0:
            return c0
        return c0 + c1 / math.sqrt(re)
    if re <= 0.0:
        return table[row, 0]
    x = (math.log10(re) - TABLE_LOG10_RE_MIN) / TABLE_LOG10_RE_STEP
    npts = table.shape[1]
    if x <= 0.0:
        return table[row, 0]
    if x >= npts - 1:
        return table[row, npts - 1]
    i = int(x)
    f = x - i
    return table[row, i] * (1.0 - f) + table[row, i + 1] * f


@numba.njit(cache=True, fastmath=FASTMATH, inline="always")
def speed_times_coefficient(speed: float, re_per_speed: float, kind: int, c0: float, c1_speed: float,
                            table: np.ndarray, row: int) -> float:
    """C(Re) |U| [m/s] for a velocity component of magnitude ``speed`` [m/s], Re = speed *
    re_per_speed (re_per_speed = w / nu [s/m]): the power law as c0 |U| + c1_speed sqrt(|U|)
    (c1_speed = c1 / sqrt(re_per_speed), ``power_law_speed_coefficient``: one square root, no
    division), or the table's coefficient times |U|."""
    if kind == KIND_POWER_LAW:
        if c1_speed == 0.0:
            return c0 * speed
        return c0 * speed + c1_speed * math.sqrt(speed)
    return coefficient(speed * re_per_speed, kind, c0, c1_speed, table, row) * speed


@numba.njit(cache=True, fastmath=FASTMATH, inline="always")
def power_law_speed_coefficient(c1: float, re_per_speed: float) -> float:
    """c1 / sqrt(re_per_speed): the power law's c1 in ``speed_times_coefficient``'s form."""
    return c1 / math.sqrt(re_per_speed)


@numba.njit(cache=True, fastmath=FASTMATH, inline="always")
def element_drag(vx, vz, om, ex, ez, nx, nz, length, rho, area, re_per_speed, kind, cn0, cn1_speed, ct0, ct1_speed,
                 table):
    """Quadratic drag on a rigid element in the (x, z) plane: (fx, fz) [N] and its moment [N m]
    about the centre, conjugate to the element's angle.

    The element (length [m], area [m^2]) has centre velocity (vx, vz) [m/s], rate om [rad/s],
    direction (ex, ez) and normal (nx, nz); fluid density rho [kg/m^3]; re_per_speed = w / nu
    [s/m] (feather width over kinematic viscosity); the power law's c1 in the form of
    ``speed_times_coefficient`` (cn1_speed, ct1_speed; unused by a table). Longitudinal drag at
    the centre; normal drag at the two Gauss points, half the area each, so that a turning
    element feels a drag moment.
    """
    ut = vx * ex + vz * ez
    unc = vx * nx + vz * nz
    ft = -0.5 * rho * area * speed_times_coefficient(abs(ut), re_per_speed, kind, ct0, ct1_speed, table, 1) * ut
    fx = ft * ex
    fz = ft * ez
    tau = 0.0
    for g in range(2):
        sg = (2 * g - 1) * GAUSS * length
        un = unc + sg * om
        fn = -0.25 * rho * area * speed_times_coefficient(abs(un), re_per_speed, kind, cn0, cn1_speed, table, 0) * un
        fx += fn * nx
        fz += fn * nz
        tau += sg * fn
    return fx, fz, tau
