"""The posterior's two savings (issue 22): delayed acceptance, exact whatever its screening model,
and settled cycles, within their tolerance of every period and exactly every period where the
guard refuses a short run."""

from __future__ import annotations

import numpy as np
import pytest

from calibrate_helpers import CONTROLLERS, GEOMETRIES, TRUTH, simulator_csv_rows, write_csv
from featherstar.calibrate.posterior.sampler import _Screen, sample

MC_SIGMAS = 4.0


def _banana(b):
    """log density of x1 ~ N(0, 1), x2 | x1 ~ N(b x1^2, 1): mean (0, b), std (1, sqrt(2 b^2 + 1))."""
    def log_likelihood(x):
        x = np.atleast_2d(x)
        return -0.5 * (x[:, 0] ** 2 + (x[:, 1] - b * x[:, 0] ** 2) ** 2)
    return log_likelihood


@pytest.mark.validation
def test_delayed_acceptance_is_exact_where_its_quadratic_model_is_wrong():
    # A curved posterior no quadratic log L describes: the first stage screens with a wrong model,
    # the second corrects it; the moments are the closed form's within Monte-Carlo errors, and the
    # second stage did refuse some of what the first let through (the model really was wrong).
    b = 0.5
    calls = []

    def ll(x):
        calls.append(len(x))
        return _banana(b)(x)

    res = sample(ll, [-8.0, -8.0], [8.0, 12.0], [0.0, 0.0], width=[1.0, 1.0], cov=np.diag([1.0, 2.0]),
                 walkers=16, samples=6000, seed=4)
    assert res.screen_from is not None and res.screened > 0 and res.screen_confirmed < 0.98
    assert sum(calls) == res.evaluations  # the screened proposals were never evaluated
    sd = np.array([1.0, np.sqrt(2 * b**2 + 1)])
    n_eff = res.effective_samples
    assert np.all(np.abs(res.mean - [0.0, b]) < MC_SIGMAS * sd / np.sqrt(n_eff)), res.mean
    # the std's Monte-Carlo error, with the banana's heavier x2 tail (kurtosis) allowed for: x 2
    assert np.all(np.abs(res.std - sd) < MC_SIGMAS * 2 * sd / np.sqrt(2 * n_eff)), res.std


def test_delayed_acceptance_saves_evaluations_on_a_gaussian_and_can_be_switched_off():
    mu, sd = np.array([1.9, 1.3]), np.array([0.02, 0.05])
    cov = np.outer(sd, sd) * np.array([[1, 0.9], [0.9, 1]])
    inv = np.linalg.inv(cov)

    def ll(x):
        d = np.atleast_2d(x) - mu
        return -0.5 * np.einsum("ki,ij,kj->k", d, inv, d)

    on = sample(ll, [0.3, 0.2], [5.0, 5.0], mu, width=sd, cov=1.3 * cov, walkers=8, samples=800, seed=3)
    off = sample(ll, [0.3, 0.2], [5.0, 5.0], mu, width=sd, cov=1.3 * cov, walkers=8, samples=800, seed=3,
                 screen=False)
    # an exact model: the second stage confirms every survivor, and only those were evaluated
    assert on.screen_confirmed == 1.0 and on.evaluations < 0.7 * off.evaluations
    assert off.screen_from is None and off.screened == 0 and off.evaluations == 8 * (off.steps + 1)
    s = on.summary()
    assert s["delayed_acceptance"]["screened"] == on.screened and s["effective_samples"] > 0


def test_screen_refuses_a_model_that_is_not_concave_or_has_too_few_points():
    scr = _Screen(np.array([-5.0]), np.array([5.0]), np.array([0.0]), np.array([1.0]))
    x = np.linspace(-2, 2, 40)[:, None]
    assert not scr.fit(x, +0.5 * x[:, 0] ** 2, 5)  # convex: no posterior's model
    assert not scr.fit(x[:3], -0.5 * x[:3, 0] ** 2, 5)  # 3 points for 3 coefficients
    assert scr.fit(x, -0.5 * x[:, 0] ** 2, 5) and scr.coef is not None
    np.testing.assert_allclose(scr(np.array([[1.0], [9.0]])), [-0.5, -np.inf], atol=1e-12)


# -- settled cycles ----------------------------------------------------------------------------

#: Two geometries, the three controllers, the source's 10 periods: controller 1 (no hold) still
#: rings after 9, controllers 2 and 3 settle within 5.
SETTLE_GEOMETRIES = [GEOMETRIES[0], GEOMETRIES[4]]
SETTLE_CYCLES = 10


@pytest.fixture(scope="module")
def settle_data(tmp_path_factory):
    from featherstar.calibrate.readers import load_data

    rows = simulator_csv_rows(TRUTH, SETTLE_GEOMETRIES, CONTROLLERS, cycles=SETTLE_CYCLES)
    path = write_csv(tmp_path_factory.mktemp("settle") / "d.csv", rows, std_N=4e-4, rng=np.random.default_rng(1))
    return load_data([path])


def test_settled_cycles_predict_within_their_tolerance_and_fall_back_exactly(settle_data):
    from featherstar.calibrate import predict as pr
    from featherstar.calibrate.observations import layout
    from featherstar.feather import SimulationOptions

    names = ("modulus_gpa", "drag_scale")
    opts = SimulationOptions(cycles=SETTLE_CYCLES)
    plan = pr.settle_plan(settle_data, names, [1.9, 1.3], options=opts)
    assert plan.planned == len(settle_data)
    held = [i for i, m in enumerate(settle_data) if m.stroke.hold > 0]
    assert all(plan.cycles[i] is not None and plan.cycles[i] < SETTLE_CYCLES for i in held), plan.cycles
    assert any(c is None for c in plan.cycles)  # controller 1 rings on: every period
    thetas = np.array([[1.9, 1.3], [1.85, 1.2], [1.95, 1.45]])
    full = pr.predict(settle_data, names, thetas, options=opts)
    short = pr.predict(settle_data, names, thetas, options=opts, settle=plan)
    sigma = layout(settle_data).sigma
    assert np.max(np.abs(short - full) / sigma) <= pr.SETTLE_TOLERANCE
    assert plan.short == len(held) * len(thetas) and plan.fallbacks == 0

    # every period through the array path: the Dataset path's numbers exactly
    every = pr.Settle((SETTLE_CYCLES,) * len(settle_data))
    np.testing.assert_array_equal(pr.predict(settle_data, names, thetas, options=opts, settle=every), full)
    # 3 periods of the ringing controller: the guard refuses them and reruns with every period
    forced = pr.Settle(tuple(3 if c is None else c for c in plan.cycles))
    np.testing.assert_array_equal(pr.predict(settle_data, names, thetas[:1], options=opts, settle=forced)[0, :],
                                  pr.predict(settle_data, names, thetas[:1], options=opts, settle=plan)[0, :])
    assert forced.fallbacks == len(settle_data) - len(held)


def test_posterior_with_settled_cycles_resumes_without_simulating(tmp_path):
    # The settled cycles are chosen once (a record in the evaluations cache beside the points), so a
    # rerun with the same seed replays everything: no simulation, the same samples.
    from featherstar.calibrate.fit import fit
    from featherstar.calibrate.posterior.sampler import posterior
    from featherstar.calibrate.readers import load_data
    from featherstar.feather import SimulationOptions
    from featherstar.model.modelfile import model_from_dict

    cycles = 10
    rows = simulator_csv_rows(TRUTH, [GEOMETRIES[0]], CONTROLLERS[::2], cycles=cycles)
    data = load_data([write_csv(tmp_path / "d.csv", rows, std_N=4e-4, rng=np.random.default_rng(2))])
    model = model_from_dict({"feather": {"drag_scale": TRUTH["drag_scale"]}}, None)
    opts = SimulationOptions(cycles=cycles)
    cache = tmp_path / "evaluations.jsonl"
    res = fit(data, ("modulus_gpa",), model=model, options=opts, start=[1.8], scan=False, cache=cache)
    runs = [posterior(data, ("modulus_gpa",), res, model=model, options=opts, cache=cache, walkers=4, samples=None,
                      steps=30, seed=3) for _ in range(2)]
    first, again = runs
    assert first.settle is not None and first.settle["cycles"][1] < cycles  # the held stroke runs short
    assert first.simulations > 0 and again.simulations == 0
    np.testing.assert_array_equal(first.samples, again.samples)
    assert first.summary()["settled_cycles"]["cycles"] == first.settle["cycles"]
