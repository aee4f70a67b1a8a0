"""Nonlinear 12-state rigid-body models of the robot: the source's eq. 6 and a consistent one.

State x = [x y z phi theta psi u v w p q r] (..., 12): position [m], Z-Y-X Euler angles [rad],
body linear velocity [m/s], body angular velocity [rad/s]. Input: the body wrench
(..., 6) = (Fx, Fy, Fz, Mx, My, Mz) [N, N m] from :mod:`featherstar.robot.wrench`.

``paper``: eq. 6 exactly as printed in the source (its rows 7-12, with g and not (m - m_w) g /
m; position and angle rates equal to the body velocities; "- q p" in u' where the standard form
has "- q w"); its frame has z down (gravity +g in w', thrust -T_tot/m), it sees only
u1 = [T_tot, tau_pitch, tau_roll] = [Fz, My, Mx] of the wrench and pairs tau_roll with the
first angular rate p (eq. 4 pairs tau_pitch with it; we follow eq. 6 and Fossen: roll about x).

``consistent``: Fossen's marine-craft form M nu' + C(nu) nu + D(nu) nu + g(eta) = tau in a
z-up world frame; gravity m g at the centre of gravity, buoyancy m_w g at the centre of buoyancy,
thrust fixed in the body (so it rotates with it), body added mass with its Coriolis and Munk terms,
linear plus quadratic damping, and the proper kinematics eta' = J(eta) nu.
"""

from __future__ import annotations

import numpy as np

from featherstar.constants import GRAVITY
from featherstar.errors import require_choice
from featherstar.robot.body import BodyParams

MODELS = ("paper", "consistent")
STATE_NAMES = ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")


def rotation_matrix(euler: np.ndarray) -> np.ndarray:
    """(..., 3, 3) body-to-world rotation R = Rz(psi) Ry(theta) Rx(phi) of (..., 3) angles [rad]."""
    phi, th, psi = np.moveaxis(np.asarray(euler, dtype=float), -1, 0)
    cf, sf, ct, st, cp, sp = np.cos(phi), np.sin(phi), np.cos(th), np.sin(th), np.cos(psi), np.sin(psi)
    R = np.empty(np.shape(phi) + (3, 3))
    R[..., 0, 0] = cp * ct
    R[..., 0, 1] = cp * st * sf - sp * cf
    R[..., 0, 2] = cp * st * cf + sp * sf
    R[..., 1, 0] = sp * ct
    R[..., 1, 1] = sp * st * sf + cp * cf
    R[..., 1, 2] = sp * st * cf - cp * sf
    R[..., 2, 0] = -st
    R[..., 2, 1] = ct * sf
    R[..., 2, 2] = ct * cf
    return R


def euler_rate_matrix(euler: np.ndarray) -> np.ndarray:
    """(..., 3, 3) T with Theta' = T omega_body for Z-Y-X angles (singular at theta = +-pi/2)."""
    phi, th, _ = np.moveaxis(np.asarray(euler, dtype=float), -1, 0)
    cf, sf, ct, tt = np.cos(phi), np.sin(phi), np.cos(th), np.tan(th)
    T = np.zeros(np.shape(phi) + (3, 3))
    T[..., 0, 0] = 1.0
    T[..., 0, 1] = sf * tt
    T[..., 0, 2] = cf * tt
    T[..., 1, 1] = cf
    T[..., 1, 2] = -sf
    T[..., 2, 1] = sf / ct
    T[..., 2, 2] = cf / ct
    return T


def paper_dynamics(x: np.ndarray, wrench: np.ndarray, body: BodyParams) -> np.ndarray:
    """x' of the source's eq. 6 as printed: (..., 12) for x (..., 12), wrench (..., 6)."""
    x = np.asarray(x, dtype=float)
    w6 = np.asarray(wrench, dtype=float)
    t_tot, pitch, roll = w6[..., 2], w6[..., 4], w6[..., 3]
    phi, th = x[..., 3], x[..., 4]
    u, v, w, p, q, r = (x[..., k] for k in range(6, 12))
    ix, iy, iz = body.inertia
    g, m = GRAVITY, body.mass
    dx = np.empty(np.broadcast_shapes(x.shape, w6.shape[:-1] + (12,)))
    dx[..., 0:6] = x[..., 6:12]
    dx[..., 6] = r * v - q * p - g * np.sin(th)
    dx[..., 7] = p * w - r * u + g * np.sin(phi) * np.cos(th)
    dx[..., 8] = q * u - p * v + g * np.cos(phi) * np.cos(th) - t_tot / m
    dx[..., 9] = (iy - iz) / ix * q * r + roll / ix
    dx[..., 10] = (iz - ix) / iy * p * r + pitch / iy
    dx[..., 11] = (ix - iy) / iz * p * q
    return dx


def consistent_dynamics(x: np.ndarray, wrench: np.ndarray, body: BodyParams) -> np.ndarray:
    """x' of the consistent Fossen-form model: (..., 12) for x (..., 12), wrench (..., 6)."""
    x = np.asarray(x, dtype=float)
    w6 = np.asarray(wrench, dtype=float)
    euler, vel, omega = x[..., 3:6], x[..., 6:9], x[..., 9:12]
    R = rotation_matrix(euler)
    Mt = body.total_mass_matrix
    ml, mr = Mt[:3], Mt[3:]
    dl, dq = np.asarray(body.linear_damping), np.asarray(body.quadratic_damping)
    nu = x[..., 6:12]
    damping = (dl + dq * np.abs(nu)) * nu
    g = GRAVITY
    weight_w = np.array([0.0, 0.0, -body.mass * g])
    buoy_w = np.array([0.0, 0.0, body.displaced_water_mass * g])
    # world -> body: R^T f, batched
    weight_b = np.einsum("...ji,j->...i", R, weight_w)
    buoy_b = np.einsum("...ji,j->...i", R, buoy_w)
    rb = np.asarray(body.buoyancy_centre)
    mlv = ml * vel
    force = -np.cross(omega, mlv) - damping[..., :3] + weight_b + buoy_b + w6[..., :3]
    moment = (-np.cross(vel, mlv) - np.cross(omega, mr * omega) - damping[..., 3:]
              + np.cross(rb, buoy_b) + w6[..., 3:])
    dx = np.empty(np.broadcast_shapes(x.shape, w6.shape[:-1] + (12,)))
    dx[..., 0:3] = np.einsum("...ij,...j->...i", R, vel)
    dx[..., 3:6] = np.einsum("...ij,...j->...i", euler_rate_matrix(euler), omega)
    dx[..., 6:9] = force / ml
    dx[..., 9:12] = moment / mr
    return dx


def dynamics(x: np.ndarray, wrench: np.ndarray, body: BodyParams, model: str = "paper") -> np.ndarray:
    """x' (..., 12) of the chosen model (``paper`` or ``consistent``)."""
    require_choice("model", model, MODELS)
    return paper_dynamics(x, wrench, body) if model == "paper" else consistent_dynamics(x, wrench, body)


def hover_thrust(body: BodyParams, model: str = "paper") -> float:
    """T_tot that holds the robot at hover [N]: m g for eq. 6 as printed, (m - m_w) g otherwise."""
    require_choice("model", model, MODELS)
    if model == "paper":
        return body.mass * GRAVITY
    return (body.mass - body.displaced_water_mass) * GRAVITY
