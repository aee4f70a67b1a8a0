"""Static equilibrium of the clamped feather under its net weight (gravity less buoyancy)."""

from __future__ import annotations

import dataclasses

import numpy as np

from featherstar import constants
from featherstar.errors import FeatherstarError
from featherstar.feather.linear import body_lengths, element_net_weight, joint_stiffness, lever_arms, stiffness_matrix
from featherstar.feather.params import FeatherParams
from featherstar.hydro.medium import WATER, Medium


@dataclasses.dataclass(frozen=True)
class StaticShape:
    """Equilibrium of the chain at a fixed root angle.

    Attributes:
        angles: (N,) absolute element angles [rad], positive tip down.
        nodes: (N + 2, 2) points along the feather (x, z) [m]: pivot at the origin, the N
            springs, the tip.
        tip_deflection: downward tip displacement from the root's line [m]
            (negative: the tip floats up, as polypropylene does in water).
    """

    angles: np.ndarray
    nodes: np.ndarray
    tip_deflection: float


def node_positions(angles: np.ndarray, element_length: float, root_angle=0.0) -> np.ndarray:
    """(..., N + 2, 2) points (x, z) [m] along chains with body angles (..., N) [rad].

    Points: the pivot (origin), the N springs, the tip; ``root_angle`` (...) [rad] turns the
    root half-element.
    """
    angles = np.asarray(angles, float)
    n = angles.shape[-1]
    lengths = np.full(n, element_length)
    lengths[-1] *= 0.5
    root = np.asarray(root_angle, float)[..., None] * np.ones(angles.shape[:-1] + (1,))
    all_angles = np.concatenate([root, angles], axis=-1)
    all_lengths = np.concatenate([[0.5 * element_length], lengths])
    steps = all_lengths[:, None] * np.stack([np.cos(all_angles), -np.sin(all_angles)], axis=-1)
    zero = np.zeros(angles.shape[:-1] + (1, 2))
    return np.concatenate([zero, np.cumsum(steps, axis=-2)], axis=-2)


def static_equilibrium(feather: FeatherParams, medium: Medium = WATER, root_angle: float = 0.0,
                       gravity: float = constants.GRAVITY, tol: float = 1e-13) -> StaticShape:
    """The chain's equilibrium under its net weight at root angle ``root_angle`` [rad]: its angles
    (``equilibrium_angles``), nodes and tip deflection."""
    theta = equilibrium_angles(feather, medium, root_angle, gravity, tol)
    nodes = node_positions(theta, feather.element_length, root_angle)
    normal_down = np.array([-np.sin(root_angle), -np.cos(root_angle)])
    return StaticShape(theta, nodes, float(nodes[-1] @ normal_down))


def equilibrium_angles(feather: FeatherParams, medium: Medium = WATER, root_angle: float = 0.0,
                       gravity: float = constants.GRAVITY, tol: float = 1e-13) -> np.ndarray:
    """(N,) body angles [rad] of the static equilibrium: K (theta - phi e_0) = Q_g(theta) solved by
    Newton's method (large deflections); what a simulation starts from (no nodes made).

    Q_g,j = cos(theta_j) sum_i B_ij w_i is the generalised force of the bodies' net weights w_i.
    """
    n = feather.elements
    le = feather.element_length
    lengths = body_lengths(feather)
    k = stiffness_matrix(feather)
    forcing = np.zeros(n)
    forcing[0] = joint_stiffness(feather)[0] * root_angle
    arm = lever_arms(lengths).T @ (lengths / le * element_net_weight(feather, medium, gravity))
    theta = np.full(n, float(root_angle))
    diagonal = np.diag_indices(n)
    for _ in range(100):
        residual = k @ theta - forcing - arm * np.cos(theta)
        jac = k.copy()
        jac[diagonal] += arm * np.sin(theta)
        delta = np.linalg.solve(jac, residual)
        theta -= delta
        if np.max(np.abs(delta)) < tol:
            return theta
    raise FeatherstarError(f"static equilibrium did not converge for {feather}")
