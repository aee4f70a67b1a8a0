"""The swim kernel's packed data: the body vector, the model's arrays, the state and mode codes.

``pack`` gathers everything the kernel needs for one configuration into a ``SwimInputs`` named
tuple of arrays (numba takes it as one argument and reads its fields by name at no cost); its
``body`` field is the (N_BODY,) vector of ``pack_body``, read back by ``unpack_body`` and indexed
by the B_* constants. All vectors are in the body frame (origin at the centre of gravity).

State y (N_STATE,): world position [m] (3), unit quaternion [w, x, y, z] body -> world (4), body
linear velocity [m/s] (3), body angular velocity [rad/s] (3). Mode codes: MODES maps
``SwimOptions.mode`` to MODE_FREE (6 DOF) or MODE_ROD (along world z, attitude frozen).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

MODE_FREE = 0
MODE_ROD = 1
MODES = {"free": MODE_FREE, "rod": MODE_ROD}

N_STATE = 13

# Body vector indices: scalars, then the first of 3 (buoyancy centre) or 6 (damping) entries.
B_MASS, B_DISPLACED_MASS, B_GRAVITY = range(3)
B_BUOYANCY_CENTRE = 3
B_LINEAR_DAMPING = 6
B_QUADRATIC_DAMPING = 12
N_BODY = 18


class BodyRow(NamedTuple):
    """The body vector's fields.

    Attributes:
        mass: robot mass m [kg] (body and attached feathers).
        displaced_water_mass: m_w [kg] (buoyancy m_w g).
        gravity: g [m/s^2].
        buoyancy_centre: (3,) r_b [m].
        linear_damping: (6,) diagonal linear damping of (u, v, w, p, q, r) [N s/m, N m s/rad].
        quadratic_damping: (6,) diagonal quadratic damping [N s^2/m^2, N m s^2/rad^2].
    """

    mass: float
    displaced_water_mass: float
    gravity: float
    buoyancy_centre: np.ndarray
    linear_damping: np.ndarray
    quadratic_damping: np.ndarray


class SwimInputs(NamedTuple):
    """One configuration's kernel inputs (K attached feathers, L layers, S table samples).

    Attributes:
        body: (N_BODY,) the body vector (``pack_body``).
        M: (6, 6) generalised mass matrix (rigid body, body and feather added mass) [kg, kg m, kg m^2].
        Minv: (6, 6) its inverse.
        pos: (K, 3) feather roots [m].
        centre: (K, 3) feather centres [m].
        normal: (K, 3) unit normals (thrust directions).
        radial: (K, 3) unit radial directions (of the radial root force).
        cdrag: (K, 2) drag on the normal velocity of each centre: quadratic [kg/m], linear [kg/s].
        layer: (K,) int64 0-based layer of each feather.
        on: (L,) int64 1 where the layer flaps.
        fz: (L, U, S) axial thrust per feather [N] at each stream speed of ``inflow``, over one
            stroke period, evenly sampled.
        fx: (L, U, S) radial root force per feather [N], same sampling.
        nsamp: (L,) int64 samples used in each layer's rows (1: a constant).
        period: (L,) stroke period of each layer [s].
        inflow: (U,) evenly spaced, increasing stream speeds [m/s] of the tables' second axis: the
            speed of a feather's centre along its thrust direction, at which the table was made
            (U = 1: one table, used at every speed; the still-water tables).
    """

    body: np.ndarray
    M: np.ndarray
    Minv: np.ndarray
    pos: np.ndarray
    centre: np.ndarray
    normal: np.ndarray
    radial: np.ndarray
    cdrag: np.ndarray
    layer: np.ndarray
    on: np.ndarray
    fz: np.ndarray
    fx: np.ndarray
    nsamp: np.ndarray
    period: np.ndarray
    inflow: np.ndarray


def pack_body(mass: float, displaced_water_mass: float, gravity: float, buoyancy_centre, linear_damping,
              quadratic_damping) -> np.ndarray:
    """(N_BODY,) body vector from its fields (see BodyRow)."""
    return np.concatenate([[mass, displaced_water_mass, gravity], np.asarray(buoyancy_centre, float).reshape(3),
                           np.asarray(linear_damping, float).reshape(6),
                           np.asarray(quadratic_damping, float).reshape(6)])


def unpack_body(body: np.ndarray) -> BodyRow:
    """The named fields of a (N_BODY,) body vector."""
    if np.shape(body) != (N_BODY,):
        raise ValueError(f"swim body vector must have shape ({N_BODY},), got {np.shape(body)}")
    return BodyRow(float(body[B_MASS]), float(body[B_DISPLACED_MASS]), float(body[B_GRAVITY]),
                   body[B_BUOYANCY_CENTRE:B_LINEAR_DAMPING].copy(), body[B_LINEAR_DAMPING:B_QUADRATIC_DAMPING].copy(),
                   body[B_QUADRATIC_DAMPING:N_BODY].copy())


def pack(body: np.ndarray, M: np.ndarray, pos, centre, normal, radial, cdrag, layer, on, fz, fx, nsamp,
         period, inflow=(0.0,)) -> SwimInputs:
    """SwimInputs with the kernel's dtypes and contiguity (Minv computed from M); see SwimInputs.
    Tables of shape (L, S) are one table each (inflow of one speed)."""
    M = _f64(M)
    fz, fx, inflow = _f64(fz), _f64(fx), _f64(inflow).reshape(-1)
    if fz.ndim == 2:
        fz, fx = fz[:, None, :].copy(), fx[:, None, :].copy()
    if fz.shape != fx.shape or fz.shape[1] != len(inflow):
        raise ValueError(f"thrust tables {fz.shape} and {fx.shape} do not match {len(inflow)} stream speeds")
    if len(inflow) > 1:
        step = np.diff(inflow)
        if step[0] <= 0 or not np.allclose(step, step[0], rtol=1e-9, atol=0.0):
            raise ValueError(f"stream speeds must be evenly spaced and increasing, got {inflow.tolist()}")
    return SwimInputs(body=_f64(body), M=M, Minv=np.linalg.inv(M), pos=_f64(pos), centre=_f64(centre),
                      normal=_f64(normal), radial=_f64(radial), cdrag=_f64(cdrag), layer=_i64(layer), on=_i64(on),
                      fz=fz, fx=fx, nsamp=_i64(nsamp), period=_f64(period), inflow=inflow)


def _f64(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=float)


def _i64(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.int64)
