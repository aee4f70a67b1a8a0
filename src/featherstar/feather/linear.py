"""The chain's linear pieces: stiffness, mass matrix about the straight shape, static weight.

Shared by the time integrator (step-size choice), the modal analysis and the statics, so that
all use the compiled kernel's discretisation: a spring k = EI / l_e in the middle of each of the N
elements, a rigid root half-element clamped to the actuator, N - 1 full bodies and a half tip body.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from featherstar import constants
from featherstar.feather.params import FeatherParams
from featherstar.hydro.medium import Medium


def joint_stiffness(feather: FeatherParams) -> np.ndarray:
    """(N,) rotational stiffness of the springs [N m/rad], EI / l_e each, root to tip."""
    return np.full(feather.elements, feather.bending_stiffness / feather.element_length)


def body_lengths(feather: FeatherParams) -> np.ndarray:
    """(N,) lengths of the moving bodies [m]: N - 1 full elements and the half-length tip."""
    lengths = np.full(feather.elements, feather.element_length)
    lengths[-1] *= 0.5
    return lengths


def stiffness_matrix(feather: FeatherParams) -> np.ndarray:
    """(N, N) K with V = 1/2 theta^T K theta for absolute angles theta and a fixed root at 0."""
    k = joint_stiffness(feather)
    n = feather.elements
    kmat = np.zeros((n, n))
    # Spring j (between bodies j - 1 and j; spring 0 ties body 0 to the root) adds k_j to both
    # bodies' diagonal entries and -k_j to the pair's.
    diagonal = k.copy()
    diagonal[:-1] += k[1:]
    kmat[np.diag_indices(n)] = diagonal
    rows = np.arange(1, n)
    kmat[rows, rows - 1] = -k[1:]
    kmat[rows - 1, rows] = -k[1:]
    return kmat


def element_added_mass(feather: FeatherParams, medium: Medium, added_mass: bool = True) -> float:
    """Added mass of one element on its normal motion [kg]: strip theory rho_f pi (w/2)^2 l_e times
    the feather's ``added_mass_coefficient`` (1 by default)."""
    if not added_mass:
        return 0.0
    strip = medium.density * math.pi * (feather.width / 2.0) ** 2 * feather.element_length
    return feather.added_mass_coefficient * strip


def element_mass(feather: FeatherParams) -> float:
    """Plastic mass of one element [kg]."""
    return feather.mass_per_length * feather.element_length


def element_net_weight(feather: FeatherParams, medium: Medium, gravity: float = constants.GRAVITY) -> float:
    """(rho_s - rho_f) V g of one element [N]; positive pulls down, negative floats up."""
    volume = feather.width * feather.thickness * feather.element_length
    return (feather.density - medium.density) * volume * gravity


def lever_arms(lengths: np.ndarray) -> np.ndarray:
    """(N, N) B with B_ij = L_j for j < i, L_i / 2 for j = i, 0 for j > i [m] (bodies' lengths L)."""
    n = len(lengths)
    b = np.tril(np.broadcast_to(lengths, (n, n)), -1).copy()
    b[np.diag_indices(n)] = np.asarray(lengths) / 2.0
    return b


def straight_mass_matrix(feather: FeatherParams, medium: Medium, added_mass: bool = True) -> np.ndarray:
    """(N, N) mass matrix [kg m^2] of the chain about the straight shape (all angles equal)."""
    lengths = body_lengths(feather)
    fraction = lengths / feather.element_length
    total = (element_mass(feather) + element_added_mass(feather, medium, added_mass)) * fraction
    b = lever_arms(lengths)
    # Straight shape: all normals parallel, so n_j^T G_i n_k = m_i + m_a,i for every i, j, k.
    mass = b.T @ (total[:, None] * b)
    mass[np.diag_indices(len(lengths))] += total * lengths**2 / 12.0
    return mass


def highest_frequency(feather: FeatherParams, medium: Medium, added_mass: bool = True) -> float:
    """Largest natural angular frequency of the linear chain about the straight shape [rad/s]."""
    return straight_frequencies(feather, medium, added_mass)[-1]


def mode_frequency(feather: FeatherParams, medium: Medium, mode: int, added_mass: bool = True) -> float:
    """Natural angular frequency [rad/s] of bending mode ``mode`` (1-based, 1 the lowest) of the
    linear chain about the straight shape (the implicit integrator's step resolves the first few)."""
    if not 1 <= mode <= feather.elements:
        raise ValueError(f"mode must be in 1..{feather.elements} (the chain's elements), got {mode!r}")
    return straight_frequencies(feather, medium, added_mass)[mode - 1]


@functools.lru_cache(maxsize=4096)
def straight_frequencies(feather: FeatherParams, medium: Medium, added_mass: bool = True) -> tuple[float, ...]:
    """(N,) natural angular frequencies [rad/s] of the linear chain about the straight shape,
    ascending. Cached (the parameters are frozen): choosing a design's integrator and steps asks
    for them about nine times, and a sweep's driver spent most of its time in these eigenproblems
    (4 ms per design before, measured by profiling a 1000-design sweep).

    The generalised problem K v = omega^2 M v is reduced with M's Cholesky factor L to the
    symmetric L^-1 K L^-T, in numpy: scipy.linalg's import (0.2-0.4 s) was the largest import of
    a single ``feather thrust``."""
    k = stiffness_matrix(feather)
    m = straight_mass_matrix(feather, medium, added_mass)
    factor = np.linalg.cholesky(m)
    half = np.linalg.solve(factor, k)  # L^-1 K
    reduced = np.linalg.solve(factor, half.T)  # L^-1 (L^-1 K)^T = L^-1 K L^-T (K symmetric)
    values = np.linalg.eigvalsh(0.5 * (reduced + reduced.T))
    return tuple(float(math.sqrt(max(v, 0.0))) for v in values)
