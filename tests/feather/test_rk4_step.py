"""RK4's planned step: the straight chain's highest frequency bounds every bent shape's, and the
step that ``plan.STABILITY_FRACTION`` takes of the stability limit stays stable where a step at
the limit is not.

The mass matrix here is the Hessian of the kinetic energy of ``test_energy.energy`` (written from
the bodies' velocities, independently of the kernel's mass matrix and of ``feather.linear``), the
spring matrix that of the joint springs k (theta_j - theta_{j-1})^2 / 2.
"""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from featherstar.errors import SimulationDiverged
from featherstar.feather import FeatherParams, simulate
from featherstar.feather import plan
from featherstar.feather.linear import highest_frequency
from featherstar.hydro import AIR, WATER
from featherstar.stroke import Stroke

sys.path.insert(0, str(Path(__file__).parent))
from test_energy import energy  # noqa: E402

pytestmark = pytest.mark.validation


def mass_and_spring_matrices(f: FeatherParams, medium, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """M(theta) (n, n) [kg m^2] by polarisation of the kinetic energy (a quadratic form in the
    rates: M_ij = T(e_i + e_j) - T(e_i) - T(e_j)), and the spring matrix K (n, n) [N m]."""
    n = f.elements
    unit = np.eye(n)

    def kinetic(rates):
        return energy(np.concatenate([theta, rates, [0.0, 0.0]]), f, medium, True, g=0.0)[1]

    single = [kinetic(unit[i]) for i in range(n)]
    m = np.array([[2 * single[i] if i == j else kinetic(unit[i] + unit[j]) - single[i] - single[j]
                   for j in range(n)] for i in range(n)])
    difference = np.eye(n) - np.eye(n, k=-1)  # theta_0 - 0 (the clamp), theta_j - theta_{j-1}
    return m, f.bending_stiffness / f.element_length * difference.T @ difference


def top_frequency(m: np.ndarray, k: np.ndarray) -> float:
    return math.sqrt(np.max(np.linalg.eigvals(np.linalg.solve(m, k)).real))


@pytest.mark.parametrize("f, medium", [(FeatherParams(0.04, 0.12), WATER), (FeatherParams(0.045, 0.08), AIR),
                                       (FeatherParams(0.05, 0.14, elements=20), WATER)])
def test_bending_never_raises_the_highest_frequency(f, medium):
    # RK4's step is set from the straight chain's omega_max; a bent chain (50 random shapes, each
    # joint bent up to 0.4 rad, so bodies up to 4 rad apart) must not ring faster. (Turning the
    # whole chain changes nothing: M depends on the bodies' angle differences alone.)
    straight = top_frequency(*mass_and_spring_matrices(f, medium, np.zeros(f.elements)))
    assert straight == pytest.approx(highest_frequency(f, medium), rel=1e-9)
    rng = np.random.default_rng(7)
    for _ in range(50):
        theta = np.cumsum(rng.uniform(-0.4, 0.4, f.elements))
        assert top_frequency(*mass_and_spring_matrices(f, medium, theta)) <= straight * (1 + 1e-9)


def _air_thrust(amplitude_deg: float, **kwargs) -> float:
    # The paper-grid design that blew up in air with a step at the stability limit (fraction 1.0).
    stroke = Stroke.from_deg(0.1, 0.5, 0.5)
    stroke = Stroke(stroke.rise, stroke.fall, stroke.hold, amplitude=math.radians(amplitude_deg))
    return float(simulate(FeatherParams.from_mm(45, 80), stroke, cycles=10, medium=AIR, integrator="rk4",
                          **kwargs).mean_thrust)


def test_rk4_planned_step_is_stable_in_air_where_the_limit_is_not(monkeypatch):
    # Air barely damps the highest mode, so an unstable step shows as growth, not as a blow-up
    # the kernel reports; the planned step must agree with a quarter of it.
    for amplitude in (40.0, 80.0):
        reference = _air_thrust(amplitude, dt_scale=0.25)
        assert _air_thrust(amplitude) == pytest.approx(reference, rel=1e-3)
    # The check can fail: 10 % past the limit (|h omega| = 3.1 > 2 sqrt(2)) the same design blows
    # up. (At 1.0 it was 359 % off without blowing up, but its whole steps gave |h omega| = 2.8299,
    # only 0.05 % past the limit.)
    monkeypatch.setattr(plan, "STABILITY_FRACTION", 1.1)
    with pytest.raises(SimulationDiverged):
        _air_thrust(40.0)

