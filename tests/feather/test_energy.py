"""Free vibration with drag and damping off conserves energy (kinetic + elastic + gravity).

The energy is computed here from the bodies' velocities and heights, independently of the
kernel's mass matrix; the state is integrated by a plain RK4 loop over the kernel's right-hand
side, started from the straight shape so that gravity sets the feather swinging.
"""

import math

import numpy as np
import pytest

from featherstar.feather import FeatherParams, SimulationOptions
from featherstar.feather import kernel
from featherstar.feather.linear import highest_frequency
from featherstar.feather.simulate import kernel_inputs
from featherstar.hydro import VACUUM, WATER, ConstantDrag
from featherstar.integrate.rk4 import IMAGINARY_AXIS_LIMIT
from featherstar.stroke import Stroke

pytestmark = pytest.mark.validation


def energy(y, f: FeatherParams, medium, added_mass: bool, g: float = 9.80665) -> tuple[float, float]:
    """(total, kinetic) energy [J] of the chain state y (root half-element fixed at angle 0)."""
    n = f.elements
    le = f.element_length
    theta, omega = y[:n], y[n:2 * n]
    lengths = np.full(n, le)
    lengths[-1] /= 2
    mu = f.mass_per_length
    ma = medium.density * math.pi * (f.width / 2) ** 2 if added_mass else 0.0
    joint = np.array([le / 2, 0.0])  # tip of the fixed root half-element
    vjoint = np.zeros(2)
    kinetic = potential = 0.0
    weight = (f.density - medium.density) * f.width * f.thickness * g  # per length
    potential += weight * (le / 2) * 0.0  # the root half-element does not move
    for i in range(n):
        e = np.array([math.cos(theta[i]), -math.sin(theta[i])])
        nrm = np.array([-math.sin(theta[i]), -math.cos(theta[i])])
        centre = joint + lengths[i] / 2 * e
        v = vjoint + lengths[i] / 2 * omega[i] * nrm
        m = mu * lengths[i]
        m_a = ma * lengths[i]
        kinetic += 0.5 * m * v @ v + 0.5 * (m + m_a) * lengths[i] ** 2 / 12 * omega[i] ** 2
        kinetic += 0.5 * m_a * (v @ nrm) ** 2
        potential += weight * lengths[i] * centre[1]
        joint = joint + lengths[i] * e
        vjoint = vjoint + lengths[i] * omega[i] * nrm
    k = f.bending_stiffness / le
    rel = np.diff(np.concatenate([[0.0], theta]))
    potential += 0.5 * k * np.sum(rel**2)
    return kinetic + potential, kinetic


def run_free(f, medium, duration, added_mass=True, gravity=9.80665, start=None, fraction=0.3):
    opts = SimulationOptions(medium=medium, drag=ConstantDrag(0.0, 0.0), added_mass=added_mass, gravity=gravity)
    p, table = kernel_inputs(f, Stroke(0.5, 0.5, 0.0, amplitude=0.0), opts)
    n = f.elements
    dt = fraction * IMAGINARY_AXIS_LIMIT / highest_frequency(f, medium, added_mass)
    y = np.zeros(2 * n + 2)
    if start is not None:
        y[:n] = start
    energies, kinetics = [], []
    t = 0.0
    while t < duration:
        k1 = kernel.evaluate(t, y, p, table, n)[0]
        k2 = kernel.evaluate(t + dt / 2, y + dt / 2 * k1, p, table, n)[0]
        k3 = kernel.evaluate(t + dt / 2, y + dt / 2 * k2, p, table, n)[0]
        k4 = kernel.evaluate(t + dt, y + dt * k3, p, table, n)[0]
        y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += dt
        e, kin = energy(y, f, medium, added_mass, gravity)
        energies.append(e)
        kinetics.append(kin)
    return np.array(energies), np.array(kinetics)


def test_large_free_vibration_in_vacuum_conserves_energy():
    # A 140 mm feather falls from straight and swings through ~20 % of its length.
    f = FeatherParams(0.03, 0.14, elements=6)
    energies, kinetics = run_free(f, VACUUM, duration=0.3)
    assert kinetics.max() > 1e-6  # it really moved
    drift = np.max(np.abs(energies))  # starts at rest, straight, at zero energy
    # RK4's truncation error at this step is ~1e-6 of the kinetic energy (it falls ~30x when dt
    # halves); a wrong inertia or force term would show at the 1e-2 level.
    assert drift < 1e-5 * kinetics.max()


def test_wet_free_vibration_conserves_energy_at_small_amplitude():
    # Buoyancy sets the feather swinging by ~1 % of L.
    f = FeatherParams(0.03, 0.12, elements=6)
    energies, kinetics = run_free(f, WATER, duration=1.0)
    assert kinetics.max() > 1e-9
    assert np.max(np.abs(energies)) < 1e-5 * kinetics.max()


@pytest.mark.parametrize("amplitude", [0.5, 1.0])
def test_wet_large_free_vibration_conserves_energy(amplitude):
    # A bent feather (body angles up to `amplitude` rad) released in still water, no drag, no
    # gravity: the energy (plastic, strip-theory fluid 1/2 m_a V_n^2, springs) must stay put.
    # The added-mass force is -m_a (dV_n/dt) n with the normal velocity's rate taken in the
    # body's frame (a.n - omega V_t). Taking it as -m_a (a.n) n instead created energy: x3.8 at
    # 0.5 rad and x24 at 1 rad within 0.5 s. RK4 at a tenth of its stability limit keeps it to
    # 4e-4 (the start excites the highest mode, which RK4 damps at larger steps).
    f = FeatherParams(0.05, 0.08, elements=6)
    energies, kinetics = run_free(f, WATER, duration=0.5, gravity=0.0,
                                  start=amplitude * np.sin(1.3 * np.arange(1, 7)), fraction=0.1)
    assert np.max(np.abs(energies / energies[0] - 1)) < 2e-3
