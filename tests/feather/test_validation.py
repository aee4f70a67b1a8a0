"""Validation of the feather model against independent truths.

Euler-Bernoulli cantilever (frequencies, sag), strip-theory added mass, closed-form rigid-plate
loads, symmetry and time reversal of drag, energy conservation, convergence in N and in dt.
"""

import math

import numpy as np
import pytest

from featherstar import constants
from featherstar.feather import FeatherParams, natural_frequencies, simulate, static_equilibrium
from featherstar.hydro import AIR, VACUUM, WATER, ConstantDrag
from featherstar.stroke import Stroke
from featherstar.stroke.profile import angle_rate_acc_scalar

pytestmark = pytest.mark.validation

# Cantilever eigenvalues beta_n L (Euler-Bernoulli; e.g. Blevins, Formulas for Natural Frequency
# and Mode Shape, table 8-1).
BETA_L = np.array([1.87510, 4.69409, 7.85476, 10.99554])

P_STAR = FeatherParams(width=0.040, length=0.120)
STROKE_STAR = Stroke.from_deg(0.1, 0.5, 0.0)


def euler_bernoulli_hz(f: FeatherParams) -> np.ndarray:
    return BETA_L**2 / (2 * math.pi * f.length**2) * math.sqrt(f.bending_stiffness / f.mass_per_length)


@pytest.mark.parametrize("width, length", [(0.015, 0.080), (0.040, 0.120), (0.050, 0.140)])
def test_vacuum_frequencies_match_euler_bernoulli(width, length):
    f = FeatherParams(width, length, elements=10)
    model = natural_frequencies(f, VACUUM)[:3]
    exact = euler_bernoulli_hz(f)[:3]
    err = np.abs(model / exact - 1)
    # Issue 2: mode 1 within 1 % at N = 10. Modes 2 and 3 have fewer elements per wavelength;
    # the midpoint layout gives 0.8 % and 1.3 %, so 2 % bounds them.
    assert err[0] < 0.01
    assert np.all(err[1:] < 0.02)


def test_frequencies_converge_second_order():
    exact = euler_bernoulli_hz(P_STAR)[0]
    errs = [abs(natural_frequencies(FeatherParams(0.04, 0.12, elements=n), VACUUM)[0] / exact - 1)
            for n in (10, 20, 40)]
    # Midpoint-rule layout: error ~ 1/N^2, so each doubling divides it by ~4 (allow 3-5).
    assert 3.0 < errs[0] / errs[1] < 5.0
    assert 3.0 < errs[1] / errs[2] < 5.0


def test_static_sag_matches_beam_theory_in_small_deflection():
    # In water polypropylene floats: q = (rho_s - rho_w) w t g < 0 and the tip rises ~1 % of L,
    # the small-deflection range where q L^4 / (8 EI) holds.
    f = P_STAR
    q = (f.density - WATER.density) * f.width * f.thickness * constants.GRAVITY
    exact = q * f.length**4 / (8 * f.bending_stiffness)
    sag = static_equilibrium(f, WATER).tip_deflection
    assert abs(exact) / f.length < 0.02
    assert sag == pytest.approx(exact, rel=0.01)


def test_static_sag_converges_to_beam_theory():
    q = (905.0 - WATER.density) * 0.04 * 0.4e-3 * constants.GRAVITY
    errs = []
    for n in (10, 20, 40):
        f = FeatherParams(0.04, 0.12, elements=n)
        exact = q * f.length**4 / (8 * f.bending_stiffness)
        errs.append(abs(static_equilibrium(f, WATER).tip_deflection / exact - 1))
    assert errs[2] < errs[1] < errs[0] < 0.01
    assert errs[2] < 0.001


def test_large_deflection_sag_is_below_linear_theory():
    # A soft feather in air sags 11 % of its length; the tip's vertical drop is then smaller than
    # the linear q L^4 / 8EI (the beam shortens its horizontal reach), never larger.
    f = FeatherParams(0.04, 0.12, elements=20)
    q = (f.density - AIR.density) * f.width * f.thickness * constants.GRAVITY
    linear = q * f.length**4 / (8 * f.bending_stiffness)
    sag = static_equilibrium(f, AIR).tip_deflection
    assert 0.95 * linear < sag < linear


def test_wet_frequency_matches_strip_theory_estimate():
    for width in (0.015, 0.05):
        f = FeatherParams(width, 0.12)
        f_vac = euler_bernoulli_hz(f)[0]
        ratio = 1 + WATER.density * math.pi * width / (4 * f.density * f.thickness)
        estimate = f_vac / math.sqrt(ratio)  # SPEC part A, strip theory
        assert natural_frequencies(f, WATER)[0] == pytest.approx(estimate, rel=0.01)


def test_wet_first_frequency_in_the_stroke_band():
    # SPEC: 0.4-2.2 Hz over the design range (w 15-50 mm, l 80-140 mm).
    lo = natural_frequencies(FeatherParams(0.050, 0.140), WATER)[0]
    hi = natural_frequencies(FeatherParams(0.015, 0.080), WATER)[0]
    assert 0.3 < lo < 0.6
    assert 1.6 < hi < 2.4


def _rigid(medium, width=0.04, length=0.12, elements=3):
    # E 1e5 times polypropylene's: the plate bends by ~1e-5 of its rigid-body motion. The steps
    # in the cosine stroke's acceleration ring the stiff chain; structural damping (critical on
    # its first mode in this medium) stops the ringing within ~1 ms, so the loads follow the
    # rigid-body closed forms. Three elements: Gauss quadrature of drag and added mass is exact
    # for a straight plate, so N does not matter here.
    stiff = FeatherParams(width, length, youngs_modulus=1.3e14, elements=elements)
    omega1 = 2 * math.pi * natural_frequencies(stiff, medium)[0]
    return FeatherParams(width, length, youngs_modulus=1.3e14, elements=elements, damping_time=2.0 / omega1)


def _stroke_kinematics(stroke, t):
    """Root angle, rate, acceleration at t, and a mask leaving out 3 % of a period after each
    jump of the acceleration (where the stiff chain still rings)."""
    kin = np.array([angle_rate_acc_scalar(x, stroke.rise, stroke.fall, stroke.hold, stroke.amplitude, 0) for x in t])
    tau = np.mod(t, stroke.period)
    edges = np.cumsum([0.0, stroke.rise, stroke.hold, stroke.fall, stroke.hold])
    calm = np.all(np.abs(tau[:, None] - edges[None, :]) > 0.03 * stroke.period, axis=1)
    return kin[:, 0], kin[:, 1], kin[:, 2], calm


def test_rigid_plate_in_vacuum_root_loads_closed_form():
    # Rigid plate rotating about its end, no gravity: tau = m L^2 / 3 phi'' and the force on the
    # root is -m a_cm with a_cm = L/2 (phi'' n - phi'^2 e).
    f = _rigid(VACUUM)
    s = Stroke.from_deg(0.3, 0.3, 0.0)
    ds = simulate(f, s, medium=VACUUM, cycles=1, gravity=0.0)
    phi, rate, acc, inner = _stroke_kinematics(s, ds.time.values)
    m, length = f.mass, f.length
    tau = m * length**2 / 3 * acc
    np.testing.assert_allclose(ds.root_torque.values[inner], tau[inner], atol=0.01 * np.abs(tau).max())
    e = np.stack([np.cos(phi), -np.sin(phi)], -1)
    n = np.stack([-np.sin(phi), -np.cos(phi)], -1)
    a_cm = length / 2 * (acc[:, None] * n - rate[:, None] ** 2 * e)
    np.testing.assert_allclose(ds.root_force.values[inner], -m * a_cm[inner], atol=0.01 * np.abs(m * a_cm).max())


def test_rigid_plate_in_water_added_mass_and_drag_torque_closed_form():
    # Strip theory for a rigid plate rotating about its end in still water, constant C_n, no
    # longitudinal drag, no gravity: normal speed r phi', so
    # tau = (m L^2/3 + m_a' L^3/3) phi'' + 1/2 C_n rho w L^4/4 |phi'| phi'.
    f = _rigid(WATER)
    s = Stroke.from_deg(0.3, 0.6, 0.1)
    cn = 2.0
    ds = simulate(f, s, medium=WATER, drag=ConstantDrag(cn, 0.0), cycles=1, gravity=0.0)
    _, rate, acc, inner = _stroke_kinematics(s, ds.time.values)
    ma_per_len = WATER.density * math.pi * (f.width / 2) ** 2
    tau = (f.mass * f.length**2 / 3 + ma_per_len * f.length**3 / 3) * acc \
        + 0.5 * cn * WATER.density * f.width * f.length**4 / 4 * np.abs(rate) * rate
    np.testing.assert_allclose(ds.root_torque.values[inner], tau[inner], atol=0.01 * np.abs(tau).max())


def _drag_part(stroke):
    f = _rigid(WATER)
    with_drag = simulate(f, stroke, medium=WATER, drag=ConstantDrag(2.0, 0.05), cycles=2)
    no_drag = simulate(f, stroke, medium=WATER, drag=ConstantDrag(0.0, 0.0), cycles=2)
    return float(with_drag.mean_thrust - no_drag.mean_thrust), with_drag


def test_symmetric_rigid_stroke_gives_zero_mean_drag_thrust():
    sym, _ = _drag_part(Stroke.from_deg(0.4, 0.4, 0.2))
    asym, ds = _drag_part(Stroke.from_deg(0.1, 0.5, 0.0))
    # rise = fall: power and return strokes are mirror images, drag's mean vertical force is 0.
    assert abs(sym) < 1e-3 * abs(asym)
    assert asym > 0  # the fast power stroke pushes water down: net upward drag thrust


def test_time_reversed_stroke_flips_drag_thrust():
    forward, _ = _drag_part(Stroke.from_deg(0.1, 0.5, 0.0))
    backward, _ = _drag_part(Stroke.from_deg(0.5, 0.1, 0.0))
    # Quadratic drag is odd in velocity; reversing time reverses every velocity.
    assert backward == pytest.approx(-forward, rel=1e-3)


def test_still_feather_reads_zero_thrust():
    # A load cell tared at rest reads 0 while the feather holds still (amplitude 0).
    ds = simulate(P_STAR, Stroke(0.2, 0.2, 0.1, amplitude=0.0), cycles=2)
    assert np.max(np.abs(ds.thrust.values)) < 1e-12


def test_thrust_converges_in_elements_and_time_step():
    # Issue 2: p* = [40, 120, 0.1, 0.5, 0]: < 2 % from N = 20 to 40, < 0.5 % when dt halves.
    n20 = float(simulate(FeatherParams(0.04, 0.12, elements=20), STROKE_STAR).mean_thrust)
    n40 = float(simulate(FeatherParams(0.04, 0.12, elements=40), STROKE_STAR).mean_thrust)
    assert abs(n40 / n20 - 1) < 0.02
    base = float(simulate(P_STAR, STROKE_STAR).mean_thrust)
    half = float(simulate(P_STAR, STROKE_STAR, dt_scale=0.5).mean_thrust)
    assert abs(half / base - 1) < 0.005
    assert base > 0


def test_linear_ramp_corners_conserve_momentum_in_vacuum():
    # Newton: with no gravity and no fluid the only force on the feather is its root's, so once
    # the motion is periodic (internal damping settles it) the root force averages to zero over
    # a period. A linear ramp's rate jumps at its corners; unless the chain gets the impulse the
    # pin passes on there (and the thrust integral counts it), the mean is off by the feather's
    # lost momentum: here -0.080 mN (8e-4 of the 96 mN peak) before corner impulses were
    # modelled; now ~1e-9 of the peak (RK4's quadrature). 1e-6 of the peak is the bound.
    f0 = FeatherParams(0.04, 0.12, elements=4)
    omega1 = 2 * math.pi * natural_frequencies(f0, VACUUM)[0]
    f = FeatherParams(0.04, 0.12, elements=4, damping_time=1.0 / omega1)
    stroke = Stroke.from_deg(0.1, 0.5, 0.0, shape="linear")
    ds = simulate(f, stroke, medium=VACUUM, gravity=0.0, cycles=4, integrator="rk4")
    peak = float(np.abs(ds.thrust).max())
    assert peak > 0.05  # the stroke really loads the root
    assert abs(float(ds.mean_thrust)) < 1e-6 * peak
    # The default ("auto") takes RK4 for linear ramps: the corners' impulses set every mode
    # ringing, which ROS34PW2's L-stability would damp out of the root force. Forced, ROS34PW2
    # leaves 4.8e-5 of the peak at its 0.9 ms step (falling as h^2), 16 times below the missing
    # impulse's 8e-4.
    ds = simulate(f, stroke, medium=VACUUM, gravity=0.0, cycles=4)
    assert str(ds.integrator.values) == "rk4"
    ds = simulate(f, stroke, medium=VACUUM, gravity=0.0, cycles=4, integrator="rosw")
    assert abs(float(ds.mean_thrust)) < 1e-4 * peak


def test_linear_ramp_thrust_converges_in_elements():
    # Issue 2's convergence criterion (< 2 % from N = 20 to 40), for linear ramps: the chain's
    # impulse at the corners makes it converge like the cosine ramp (1/N^2). Without it the
    # error was O(1/N): controller 1 read 7.67, 9.10, 9.88 mN at N = 10, 20, 40 (8.6 % from 20
    # to 40); with it 10.31, 10.56, 10.63 mN (0.7 %), against 10.64 mN at N = 80.
    stroke = Stroke.from_deg(0.1, 0.5, 0.0, shape="linear")
    n20 = float(simulate(FeatherParams(0.04, 0.12, elements=20), stroke, cycles=6).mean_thrust)
    n40 = float(simulate(FeatherParams(0.04, 0.12, elements=40), stroke, cycles=6).mean_thrust)
    assert abs(n40 / n20 - 1) < 0.02
