"""The linearly implicit integrator (ROS34PW2, featherstar.feather.rosenbrock) against independent
truths: its order with a Jacobian that is not the true one (the W-method property it relies on),
its order on the chain, its agreement with RK4 at a fine step on a seeded sample of the paper
grid, its energy error, and a step that does not shrink with N."""

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from featherstar.feather import FeatherParams, SimulationOptions, simulate
from featherstar.feather import kernel, rosenbrock
from featherstar.feather.chain import N_WORK, body_constants, rhs
from featherstar.feather.layout import N_OUT
from featherstar.feather.plan import design_integrator, rosw_step, time_step
from featherstar.feather.simulate import ADAPTIVE_TOLERANCE, INTEGRATORS, kernel_inputs
from featherstar.hydro import VACUUM, WATER, ConstantDrag
from featherstar.stroke import ServoModel, Stroke, stroke_angle

pytestmark = pytest.mark.validation


def _energy_function():
    """The independent energy of tests/feather/test_energy.py (bodies' velocities and heights)."""
    spec = importlib.util.spec_from_file_location("feather_energy_truth", Path(__file__).with_name("test_energy.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.energy


energy = _energy_function()


def _order(errors):
    return [math.log2(errors[i] / errors[i + 1]) for i in range(len(errors) - 1)]


def test_tableau_is_third_order_with_a_wrong_jacobian():
    # A plain NumPy transcription of the transformed Rosenbrock form (Hairer & Wanner IV.7) with
    # the module's coefficients, on a forced nonlinear oscillator, with J deliberately not the
    # Jacobian (and J = 0): a W-method keeps order 3 for any J. A Rosenbrock method that needs
    # the exact Jacobian drops to order 1-2 here.
    def f(t, y):
        return np.array([y[1], -4.0 * y[0] - 0.3 * y[1] ** 3 + math.sin(3.0 * t) - 0.5 * math.sin(y[0])])

    def run(h, jac):
        y, t = np.array([1.0, 0.0]), 0.0
        w = np.eye(2) / (h * rosenbrock.GAMMA) - jac
        for _ in range(int(round(2.0 / h))):
            u = []
            for i in range(rosenbrock.STAGES):
                yi = y + sum(rosenbrock.A_T[i, j] * u[j] for j in range(i))
                r = f(t + rosenbrock.C_STAGE[i] * h, yi) + sum(rosenbrock.C_T[i, j] / h * u[j] for j in range(i))
                u.append(np.linalg.solve(w, r))
            y = y + sum(rosenbrock.M_T[j] * u[j] for j in range(rosenbrock.STAGES))
            t += h
        return y

    for jac in (np.array([[0.0, 1.0], [-3.0, -0.1]]), np.zeros((2, 2))):
        ref = run(1 / 1280, jac)
        errors = [np.abs(run(h, jac) - ref).max() for h in (0.1, 0.05, 0.025)]
        # Order 3 within 0.3 (measured 3.01-3.12).
        assert min(_order(errors)) > 2.7, errors


def test_embedded_solution_is_second_order_with_a_wrong_jacobian():
    # The error estimate of the step-size control is y - y_hat, y_hat the embedded solution of
    # weights b-hat (Rang & Angermann 2005, table 4.1): it must be of order 2 for any J (else the
    # estimate would not shrink as h^3 per step and the control would mis-size steps). Same
    # NumPy transcription as above, with M_T - E_T as the weights; measured 2.0-2.1.
    def f(t, y):
        return np.array([y[1], -4.0 * y[0] - 0.3 * y[1] ** 3 + math.sin(3.0 * t) - 0.5 * math.sin(y[0])])

    def run(h, jac, weights):
        y, t = np.array([1.0, 0.0]), 0.0
        w = np.eye(2) / (h * rosenbrock.GAMMA) - jac
        for _ in range(int(round(2.0 / h))):
            u = []
            for i in range(rosenbrock.STAGES):
                yi = y + sum(rosenbrock.A_T[i, j] * u[j] for j in range(i))
                r = f(t + rosenbrock.C_STAGE[i] * h, yi) + sum(rosenbrock.C_T[i, j] / h * u[j] for j in range(i))
                u.append(np.linalg.solve(w, r))
            y = y + sum(weights[j] * u[j] for j in range(rosenbrock.STAGES))
            t += h
        return y

    embedded = rosenbrock.M_T - rosenbrock.E_T
    for jac in (np.array([[0.0, 1.0], [-3.0, -0.1]]), np.zeros((2, 2))):
        ref = run(1 / 1280, jac, rosenbrock.M_T)
        errors = [np.abs(run(h, jac, embedded) - ref).max() for h in (0.05, 0.025, 0.0125)]
        assert 1.8 < min(_order(errors)) and max(_order(errors)) < 2.5, errors


def test_o_n_solves_equal_the_dense_matrices():
    # chain_solve (the articulated-inertia recursion, with and without the Rosenbrock springs)
    # against the dense O(n^2) mass matrix (chain.mass_matrix, itself checked
    # against the NumPy model through the right-hand side) and linear.stiffness_matrix, at random
    # large deflections: equal to round-off (measured 6e-14 relative at N = 40).
    from featherstar.feather.chain import W_C, W_S, chain_solve, mass_matrix
    from featherstar.feather.layout import P_K
    from featherstar.feather.linear import stiffness_matrix

    rng = np.random.default_rng(14)
    for n in (2, 3, 10, 40):
        f = FeatherParams(0.04, 0.12, elements=n)
        p, _ = kernel_inputs(f, Stroke.from_deg(0.1, 0.5, 0.0), SimulationOptions())
        w = np.zeros((N_WORK, n))
        body_constants(p, n, w)
        theta = rng.uniform(-1.5, 1.5, n)
        w[W_C], w[W_S] = np.cos(theta), np.sin(theta)
        dense = np.zeros((n, n))
        mass_matrix(n, w, dense)
        pattern = stiffness_matrix(f) / p[P_K]
        for kappa in (0.0, 1e-3, 10.0):
            x = rng.normal(size=n)
            a = x.copy()
            chain_solve(n, w, W_C, W_S, a, kappa)
            np.testing.assert_allclose((dense + kappa * pattern) @ a, x, rtol=0, atol=1e-12 * np.abs(x).max())


def test_stage_solve_equals_the_dense_w_matrix():
    # w_solve (three fused O(n) passes) against the dense W = s I - J, J = [[0, I], [-M0^-1 K,
    # -eta M0^-1 K]] on (theta, theta'), and u = r / s on the other states, at random large
    # deflections and a range of s = 1 / (h gamma): equal to round-off.
    from featherstar.feather.chain import W_C, W_C0, W_S, W_S0, W_SFAC, chain_factor, mass_matrix
    from featherstar.feather.layout import P_ETA, P_K
    from featherstar.feather.linear import stiffness_matrix

    rng = np.random.default_rng(9)
    for n in (2, 3, 10, 40):
        f = FeatherParams(0.04, 0.12, elements=n, damping_time=2e-3)
        p, _ = kernel_inputs(f, Stroke.from_deg(0.1, 0.5, 0.0), SimulationOptions())
        k, eta = p[P_K], p[P_ETA]
        w = np.zeros((N_WORK, n))
        body_constants(p, n, w)
        theta = rng.uniform(-1.5, 1.5, n)
        w[W_C0], w[W_S0] = np.cos(theta), np.sin(theta)
        dense_m = np.zeros((n, n))
        w[W_C], w[W_S] = w[W_C0], w[W_S0]  # mass_matrix reads these rows
        mass_matrix(n, w, dense_m)
        stiff = np.linalg.solve(dense_m, stiffness_matrix(f))
        jac = np.block([[np.zeros((n, n)), np.eye(n)], [-stiff, -eta * stiff]])
        for s in (10.0, 1e3, 1e5):
            chain_factor(n, w, W_C0, W_S0, (1.0 + eta * s) * k / (s * s), W_SFAC)
            r = rng.normal(size=2 * n + 2)
            u = r.copy()
            rosenbrock.w_solve(n, s, k, eta, u, w, np.zeros((2, n)))
            want = np.linalg.solve(s * np.eye(2 * n) - jac, r[:2 * n])
            np.testing.assert_allclose(u[:2 * n], want, rtol=0, atol=1e-10 * np.abs(want).max())
            np.testing.assert_allclose(u[2 * n:], r[2 * n:] / s, rtol=1e-15)


def _tolerance(monkeypatch, tol):
    """ROS34PW2 under error control at tolerance tol (0: the default fixed steps of rosw_step)."""
    monkeypatch.setattr(sys.modules["featherstar.feather.simulate"], "ROSW_TOLERANCE", tol)


def test_chain_thrust_converges_third_order(monkeypatch):
    # p* at N = 6 over 2 cycles (the start-up transient, the hardest part): the cycle means at
    # 1/2, 1/4, 1/8 of the fixed step against 1/64 (at the full step the fall is pre-asymptotic).
    _tolerance(monkeypatch, 0.0)
    f, s = FeatherParams(0.04, 0.12, elements=6), Stroke.from_deg(0.1, 0.5, 0.0)

    def means(scale):
        return simulate(f, s, cycles=2, samples_per_cycle=4, integrator="rosw", dt_scale=scale).cycle_mean_thrust.values

    ref = means(1 / 64)
    errors = [np.abs(means(d) - ref).max() for d in (0.5, 0.25, 0.125)]
    assert min(_order(errors)) > 2.6, errors


def _paper_grid_sample(count, seed):
    rng = np.random.default_rng(seed)
    feathers, strokes = [], []
    for _ in range(count):
        w = int(rng.choice(np.arange(15, 51, 5)))
        length = int(rng.choice((80, 100, 120, 140)))
        rise, fall, hold = rng.choice((0.1, 0.5)), rng.choice((0.5, 1.0)), rng.choice((0.0, 0.5, 1.0))
        feathers.append(FeatherParams.from_mm(w, length))
        strokes.append(Stroke.from_deg(float(rise), float(fall), float(hold)))
    return feathers, strokes


def test_agrees_with_fine_rk4_on_a_seeded_sample_of_the_paper_grid():
    # The bar: within 0.2 % of RK4 at an eighth of its step on every design above 5 % of
    # the best thrust (benchmarks/bench_feather.py checks all 384; this is 8 of them).
    feathers, strokes = _paper_grid_sample(8, seed=14)
    new = simulate(feathers, strokes, samples_per_cycle=4, integrator="rosw").mean_thrust.values
    ref = simulate(feathers, strokes, samples_per_cycle=4, integrator="rk4", dt_scale=1 / 8).mean_thrust.values
    big = np.abs(ref) > 0.05 * 0.0246  # 5 % of the grid's best thrust, 24.6 mN (docs/feather.md)
    assert big.sum() >= 4
    np.testing.assert_array_less(np.abs(new[big] / ref[big] - 1), 0.002)


def _free_vibration(f, medium, duration, h, gravity=9.80665):
    """Energies (total, kinetic) [J] of a feather released straight with the root fixed, stepped
    by the kernel's ROS34PW2 step (drag off); see tests/feather/test_energy.py."""
    opts = SimulationOptions(medium=medium, drag=ConstantDrag(0.0, 0.0), gravity=gravity)
    p, table = kernel_inputs(f, Stroke(0.5, 0.5, 0.0, amplitude=0.0), opts)
    n = f.elements
    y = np.zeros(2 * n + 2)
    kw = np.zeros((rosenbrock.N_WORK_ROWS, y.size))
    out = np.zeros(N_OUT)
    w = np.zeros((N_WORK, n))
    body_constants(p, n, w)
    wm, tmp = np.zeros((n, n)), np.zeros((2, n))
    totals, kinetics = [], []
    for _ in range(int(round(duration / h))):
        rhs(1, 0.0, y, p, table, n, kw[rosenbrock.F0], out, w, wm)
        assert rosenbrock.w_step(1, 0.0, h, y, p, table, n, kw, out, w, tmp)
        e, k = energy(y, f, medium, True, gravity)
        totals.append(e)
        kinetics.append(k)
    return np.array(totals), np.array(kinetics)


@pytest.mark.parametrize("medium", [VACUUM, WATER], ids=["vacuum", "water"])
def test_energy_error_at_the_default_step_is_small_and_dissipative(medium):
    # Drag and damping off: the exact energy is constant (0, released at rest straight). ROS34PW2
    # is L-stable, so its error is a loss (the unresolved high modes are damped), never a gain.
    # Measured at the hold step of this design: vacuum 0.3 s, loss 1.4e-3 of the largest kinetic
    # energy at h = 2.5 ms (it falls 4x per halving); water 1 s, 2e-5 at 2.5 ms.
    f = FeatherParams(0.03, 0.14, elements=6)
    stroke = Stroke.from_deg(0.1, 0.5, 0.0)
    h = rosw_step(f, stroke, SimulationOptions(medium=medium, integrator="rosw"))
    totals, kinetics = _free_vibration(f, medium, 0.3 if medium is VACUUM else 1.0, h)
    assert kinetics.max() > 1e-9  # it really moved
    # Never more than round-off above the start (a gain would mean an instability).
    assert totals.max() < 1e-9 * kinetics.max()
    # The loss: within 1 % of the largest kinetic energy (a wrong force or inertia shows at 1e-2
    # of the energy per period, and diverges; the RK4 test holds 1e-5 at its 5x smaller step).
    assert -totals.min() < 0.01 * kinetics.max(), (h, -totals.min() / kinetics.max())


def test_step_does_not_shrink_with_elements():
    # RK4's step falls 4x per doubling of N (the highest mode grows as N^2); ROS34PW2's follows
    # the ramps and the second wet mode, which converges with N (within 2 % from N = 10 to 40).
    s = Stroke.from_deg(0.1, 0.5, 0.5)
    steps = [time_step(FeatherParams(0.04, 0.12, elements=n), s, SimulationOptions(integrator="rosw"))
             for n in (10, 20, 40)]
    rk4 = [time_step(FeatherParams(0.04, 0.12, elements=n), s, SimulationOptions(integrator="rk4"))
           for n in (10, 20, 40)]
    assert max(steps) / min(steps) < 1.02
    assert rk4[0] / rk4[2] > 10


def test_p_star_at_40_elements_agrees_with_rk4():
    # The converged p* (N = 40), where auto takes ROS34PW2 at a 2 ms step: within the issue's
    # 0.2 % of RK4 at its own (stability-held, 0.155 ms) step; measured -0.063 % (bench_feather; without the f_t
    # term -0.37 %: order reduction on the root-forced stiff modes).
    f, s = FeatherParams(0.04, 0.12, elements=40), Stroke.from_deg(0.1, 0.5, 0.0)
    new = simulate(f, s, samples_per_cycle=4)
    assert str(new.integrator.values) == "rosw"
    ref = simulate(f, s, samples_per_cycle=4, integrator="rk4")
    assert abs(float(new.mean_thrust) / float(ref.mean_thrust) - 1) < 0.002


def test_auto_takes_rosw_where_rk4_is_held_by_stability():
    # p* at N = 10: RK4's stability step (2.48 ms) is longer than ROS34PW2's ramp-held 2.22 ms: RK4. At N = 40
    # RK4 would need 0.155 ms: ROS34PW2 at its accuracy step.
    s = Stroke.from_deg(0.1, 0.5, 0.0)
    opts = SimulationOptions()
    assert opts.integrator == "auto"
    assert design_integrator(FeatherParams(0.04, 0.12), s, opts) == "rk4"
    assert design_integrator(FeatherParams(0.04, 0.12, elements=40), s, opts) == "rosw"
    ds = simulate([FeatherParams(0.04, 0.12), FeatherParams(0.04, 0.12, elements=40)], s, cycles=1)
    assert list(ds.integrator.values) == ["rk4", "rosw"]
    # With a servo model (its rate limit is not smooth) auto keeps RK4.
    assert design_integrator(FeatherParams(0.04, 0.12, elements=40), s, SimulationOptions(servo=ServoModel())) == "rk4"


def test_error_control_converges_with_its_tolerance(monkeypatch):
    # The adaptive step's whole point: the thrust error follows the tolerance. p* at N = 6, two
    # cycles, against RK4 at an eighth of its step; tolerance 1e-3, 1e-4, 1e-5 (measured errors
    # fall 2.7-23x per decade, as a third-order method's local control predicts: h ~ tol^1/3
    # and a global error ~ h^3 ~ tol... less the rejections' slack, which moves one decade's gain
    # with the step sequence: 2.7e-3, 1.2e-4, 4.3e-5). Each decade must gain 2x, the two 20x.
    module = sys.modules["featherstar.feather.simulate"]
    f, s = FeatherParams(0.04, 0.12, elements=6), Stroke.from_deg(0.1, 0.5, 0.0)
    ref = float(simulate(f, s, cycles=2, samples_per_cycle=4, integrator="rk4", dt_scale=1 / 8).mean_thrust)
    errors, steps = [], []
    for tol in (1e-3, 1e-4, 1e-5):
        monkeypatch.setattr(module, "ROSW_TOLERANCE", tol)
        ds = simulate(f, s, cycles=2, samples_per_cycle=4, integrator="rosw")
        errors.append(abs(float(ds.mean_thrust) / ref - 1))
        steps.append(int(ds.steps))
    assert errors[0] > 2 * errors[1] > 4 * errors[2], errors
    assert errors[0] > 20 * errors[2], errors
    assert steps[0] < steps[1] < steps[2]


def test_samples_sit_at_exact_times_and_match_fixed_steps(monkeypatch):
    # Error-controlled steps do not land on the output times; the samples come from the cubic
    # Hermite interpolant of each step (then one right-hand side) at exactly k * period / S. At
    # p*, N = 10, ROS34PW2's fixed steps at 0.3 of its 2.2 ms (45 per rise) put every 9th step
    # start on those times, so the fixed run samples the same instants: the thrust samples agree within
    # 1 % of the peak, median 0.2 % (measured 0.39 % and 0.08 %: the interpolated state's small
    # error in the stiff modes shows in the accelerations, hence in the root force; a sample
    # taken at the nearest step start instead of the sample time would be off by up to 10 %).
    f, s = FeatherParams(0.04, 0.12), Stroke.from_deg(0.1, 0.5, 0.0)
    _tolerance(monkeypatch, ADAPTIVE_TOLERANCE)
    adaptive = simulate(f, s, cycles=3, integrator="rosw")
    np.testing.assert_allclose(adaptive.time.values, np.arange(300) * 0.006, rtol=0, atol=1e-12)
    _tolerance(monkeypatch, 0.0)
    fixed = simulate(f, s, cycles=3, integrator="rosw", dt_scale=0.3)
    np.testing.assert_allclose(fixed.time.values, adaptive.time.values, rtol=0, atol=1e-12)
    peak = float(np.abs(fixed.thrust).max())
    diff = np.abs(adaptive.thrust.values - fixed.thrust.values)
    assert diff.max() < 0.01 * peak and np.median(diff) < 0.002 * peak
    np.testing.assert_allclose(adaptive.root_angle.values, stroke_angle(s, adaptive.time.values), atol=1e-12)
    np.testing.assert_allclose(adaptive.commanded_angle.values, stroke_angle(s, adaptive.time.values), atol=1e-12)


def test_adaptive_steps_do_not_grow_with_elements(monkeypatch):
    # The error control resolves the low modes; the chain's highest ones (growing as N^2) are
    # damped by L-stability and never set the step: p*'s step counts at N = 10, 20, 40 are within
    # 20 % of each other (measured 3018, 3172, 3111), where RK4's grow 16x.
    _tolerance(monkeypatch, ADAPTIVE_TOLERANCE)
    s = Stroke.from_deg(0.1, 0.5, 0.0)
    steps = [int(simulate(FeatherParams(0.04, 0.12, elements=n), s, samples_per_cycle=4, integrator="rosw").steps)
             for n in (10, 20, 40)]
    assert max(steps) / min(steps) < 1.2, steps


def test_integrator_codes_match_the_kernel():
    assert INTEGRATORS == {"rk4": kernel.METHOD_RK4, "rosw": kernel.METHOD_ROSW}
    with pytest.raises(ValueError, match="integrator must be one of"):
        SimulationOptions(integrator="euler")


def test_auto_takes_rk4_for_linear_ramps_in_water():
    # A linear ramp's corner impulses ring every mode, which ROS34PW2 damps out of the root force:
    # forced on these two designs it is 7.5 % and 0.4 % off RK4 at an eighth of its step (cosine
    # ramps: 0.05 %); auto takes RK4 and stays within the 0.2 % (measured 0.02 %).
    feathers = [FeatherParams.from_mm(45, 140), FeatherParams.from_mm(45, 80)]
    strokes = [Stroke.from_deg(0.5, 0.5, 0.0, shape="linear"), Stroke.from_deg(0.1, 0.5, 0.0, shape="linear")]
    ref = simulate(feathers, strokes, samples_per_cycle=4, integrator="rk4", dt_scale=1 / 8).mean_thrust.values
    auto = simulate(feathers, strokes, samples_per_cycle=4)
    assert list(auto.integrator.values) == ["rk4", "rk4"]
    np.testing.assert_array_less(np.abs(auto.mean_thrust.values / ref - 1), 0.002)
    forced = simulate(feathers, strokes, samples_per_cycle=4, integrator="rosw").mean_thrust.values
    assert np.abs(forced / ref - 1).max() > 0.02  # why auto does not take it
