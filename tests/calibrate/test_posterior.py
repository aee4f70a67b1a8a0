"""The posterior (``calibrate feather --posterior``): the sampler against closed-form posteriors,
end to end on simulator data of a known truth (calibrate_helpers), bad input, the model file."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest
from scipy import stats

from calibrate_helpers import CONTROLLERS, GEOMETRIES, TRUTH, simulator_csv_rows, write_csv
from featherstar.calibrate.posterior.sampler import sample
from featherstar.cli import main

#: Mean and std are compared within this many Monte-Carlo standard errors (sigma sqrt(tau / n) for
#: the mean, sigma / sqrt(2 n / tau) for the std): a 4-sigma miss has probability ~6e-5 per check.
MC_SIGMAS = 4.0


def _gaussian(mu, cov):
    inv = np.linalg.inv(cov)

    def log_likelihood(x):
        d = np.atleast_2d(x) - mu
        return -0.5 * np.einsum("ki,ij,kj->k", d, inv, d)
    return log_likelihood


def _mc_errors(res, sigma):
    """Monte-Carlo standard errors of the mean and of the std, from the effective sample size."""
    n_eff = len(res.samples) * res.thin / float(np.max(res.tau))
    return sigma / np.sqrt(n_eff), sigma / np.sqrt(2 * n_eff)


@pytest.mark.validation
@pytest.mark.parametrize("proposal", ["jacobian", "none"])
def test_sampler_recovers_a_correlated_gaussian(proposal):
    # Linear model with Gaussian noise and a flat prior far wider than the likelihood: the
    # posterior is exactly N(mu, C) (closed form). The proposal's covariance is deliberately off
    # (1.3 x C, started 0.3 sigma away), so the check does not pass by returning the proposal.
    mu = np.array([1.9, 1.3])
    sd = np.array([0.02, 0.05])
    rho = 0.9
    cov = np.outer(sd, sd) * np.array([[1, rho], [rho, 1]])
    res = sample(_gaussian(mu, cov), [0.3, 0.2], [5.0, 5.0], mu + 0.3 * sd, width=sd,
                 cov=1.3 * cov if proposal == "jacobian" else None, walkers=16, samples=4000, seed=3)
    assert res.samples.shape == (4000, 2)
    assert res.tau_reliable and 0.1 < res.acceptance < 0.9
    se_mean, se_std = _mc_errors(res, sd)
    assert np.all(np.abs(res.mean - mu) < MC_SIGMAS * se_mean), (res.mean, mu, se_mean)
    assert np.all(np.abs(res.std - sd) < MC_SIGMAS * se_std), (res.std, sd, se_std)
    # correlation: its sampling std is ~(1 - rho^2) / sqrt(n_eff) (Fisher), 0.19 / sqrt(n_eff)
    n_eff = len(res.samples) * res.thin / float(np.max(res.tau))
    assert abs(np.corrcoef(res.samples.T)[0, 1] - rho) < MC_SIGMAS * (1 - rho**2) / np.sqrt(n_eff)
    # quantiles of a Gaussian: mu +- 1.96 sd, within a few Monte-Carlo errors (density-scaled: ~2.3 x the mean's)
    assert np.all(np.abs(res.q975 - (mu + 1.96 * sd)) < MC_SIGMAS * 2.3 * se_mean)
    assert np.all(np.abs(res.q025 - (mu - 1.96 * sd)) < MC_SIGMAS * 2.3 * se_mean)


@pytest.mark.validation
def test_sampler_respects_bounds_of_a_truncated_gaussian():
    # Independent Gaussians N(0, 1) and N(0, 2^2), the prior's box cutting both: each marginal is
    # a truncated normal, whose mean and std are closed form (scipy.stats.truncnorm).
    sd = np.array([1.0, 2.0])
    low, high = np.array([-0.5, -1.0]), np.array([3.0, 1.0])
    res = sample(_gaussian(np.zeros(2), np.diag(sd**2)), low, high, [0.2, 0.0], width=sd,
                 cov=np.diag(sd**2), walkers=16, samples=6000, seed=5)
    assert np.all(res.samples >= low) and np.all(res.samples <= high)
    truth = [stats.truncnorm(lo / s, hi / s, scale=s) for lo, hi, s in zip(low, high, sd)]
    se_mean, se_std = _mc_errors(res, np.array([t.std() for t in truth]))
    assert np.all(np.abs(res.mean - [t.mean() for t in truth]) < MC_SIGMAS * se_mean)
    assert np.all(np.abs(res.std - [t.std() for t in truth]) < MC_SIGMAS * se_std)


def test_sampler_with_a_fixed_number_of_steps_and_its_summary():
    res = sample(_gaussian(np.zeros(1), np.eye(1)), [-10.0], [10.0], [0.0], cov=np.eye(1), walkers=4, samples=None,
                 steps=40, seed=1)
    assert res.steps == 40 and len(res.samples) == 4 * len(range(res.burn_in, 40, res.thin))
    s = res.summary()
    assert set(s) >= {"samples", "mean", "std", "q2_5", "q97_5", "acceptance", "tau", "burn_in", "thin"}
    json.dumps(s)  # plain JSON


# -- end to end on simulator data of a known truth --------------------------------------------

#: Two designs, the modulus fitted with the drag scale known (a model file), 2 stroke periods on
#: both sides (data and fit simulate the same start-up): fast enough for CI.
E2E_GEOMETRIES = GEOMETRIES[::4]
E2E_CONTROLLERS = CONTROLLERS[:1]
E2E_CYCLES = 2
E2E_STD_N = 4e-4


@pytest.fixture(scope="module")
def e2e_rows():
    return simulator_csv_rows(TRUTH, E2E_GEOMETRIES, E2E_CONTROLLERS, cycles=E2E_CYCLES)


def _known_drag(tmp_path):
    path = tmp_path / "drag.toml"
    path.write_text(f"[feather]\ndrag_scale = {TRUTH['drag_scale']!r}\n")
    return path


def _run(tmp_path, data, out, capsys, *extra):
    args = ["-q", "calibrate", "feather", "--data", str(data), "--fit", "modulus", "--start", "1.8", "--out", str(out),
            "--cycles", str(E2E_CYCLES), "--model-file", str(_known_drag(tmp_path)), "--json", *extra]
    assert main(args) == 0
    return json.loads(capsys.readouterr().out)


def test_posterior_end_to_end_covers_the_truth_and_resumes(tmp_path, e2e_rows, capsys):
    from featherstar.model import load_model

    data = write_csv(tmp_path / "noisy.csv", e2e_rows, std_N=E2E_STD_N, rng=np.random.default_rng(11))
    out = tmp_path / "fit"
    res = _run(tmp_path, data, out, capsys, "--posterior", "--walkers", "8", "--samples", "160", "--seed", "2")
    post = res["posterior"]
    name = "modulus_gpa"
    assert post["samples"] == 160 and post["walkers"] == 8
    assert post["q2_5"][name] <= TRUTH[name] <= post["q97_5"][name], post
    # near-linear model: the posterior's std is the Jacobian's within sampling error (160 samples,
    # tau ~1-2 steps: ~10 %); issue 9's check: within a factor ~2
    ratio = post["std"][name] / res["std"][name]
    assert 0.5 < ratio < 2.0, ratio
    assert post["simulations"] > 0 and str(out / "posterior_corner.png") in res["files"]
    assert (out / "posterior_corner.png").stat().st_size > 10_000

    # the model file: [posterior] round-trips, each fitted value's std is the posterior's
    model = load_model(out / "model.toml")
    assert model.posterior_names == (name,)
    assert model.posterior.shape == (160, 1)
    assert model.posterior.mean() == pytest.approx(post["mean"][name], rel=1e-12)
    assert model.feather[name][1].std == pytest.approx(post["std"][name], rel=1e-12)
    assert model.feather["drag_scale"][0] == TRUTH["drag_scale"]  # the base model's value kept
    assert model.fit["jacobian_std"][name] == pytest.approx(res["std"][name])

    # interrupted or repeated: the same seed replays every point from evaluations.jsonl
    again = _run(tmp_path, data, out, capsys, "--posterior", "--walkers", "8", "--samples", "160", "--seed", "2")
    assert again["simulations"] == 0 and again["posterior"]["simulations"] == 0
    assert again["posterior"]["mean"] == post["mean"] and again["posterior"]["std"] == post["std"]
    assert np.array_equal(load_model(out / "model.toml").posterior, model.posterior)


@pytest.mark.slow
def test_posterior_interval_covers_the_truth_20_draws(tmp_path, e2e_rows, capsys):
    # 20 seeded noise draws, each with its own sampler seed (one seed for all would repeat the same
    # Monte-Carlo error in every draw): the posterior's 95 % interval covers the truth in >= 17
    # (issue 9's figure for the fit's interval; P(< 17 | 95 %) = 1.6 %). Measured: 17, the
    # Jacobian's interval 18 on the same draws (two draws lie 2.7 and 3.2 std from the truth).
    covered = 0
    for seed in range(20):
        data = write_csv(tmp_path / f"noisy{seed}.csv", e2e_rows, std_N=E2E_STD_N, rng=np.random.default_rng(seed))
        post = _run(tmp_path, data, tmp_path / f"fit{seed}", capsys, "--posterior", "--walkers", "4",
                    "--samples", "200", "--seed", str(seed), "--no-figures")["posterior"]
        covered += post["q2_5"]["modulus_gpa"] <= TRUTH["modulus_gpa"] <= post["q97_5"]["modulus_gpa"]
    assert covered >= 17, covered


# -- bad input: refused before any simulation -------------------------------------------------

@pytest.fixture
def no_simulation(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("simulated before the input was checked")
    monkeypatch.setattr("featherstar.calibrate.fit.predict", refuse)


@pytest.mark.parametrize("flags, needle", [
    (["--posterior", "--samples", "0"], "argument --samples: expected an integer in [1, 1000000]"),
    (["--posterior", "--samples", "100000000000000000000"], "argument --samples: expected an integer in [1, 1000000]"),
    (["--posterior", "--steps", "100000000000000000000"], "argument --steps: expected an integer in [1, 100000]"),
    (["--posterior", "--walkers", "3"], "--walkers (2 x 2 fitted parameters at least) must be an integer >= 4, got 3"),
    (["--posterior", "--samples", "10", "--steps", "10"], "not allowed with argument --samples"),
    (["--walkers", "8"], "--walkers need --posterior"),
])
def test_bad_posterior_flags_refused_before_any_simulation(tmp_path, capsys, no_simulation, flags, needle):
    data = write_csv(tmp_path / "d.csv", [(40.0, 120.0, CONTROLLERS[0], 0.01)], std_N=4e-4)
    out = tmp_path / "out"
    assert main(["calibrate", "feather", "--data", str(data), "--fit", "modulus,drag_scale", "--out", str(out),
                 *flags]) == 2
    assert needle in capsys.readouterr().err
    assert not out.exists()


def test_missing_emcee_names_the_calibrate_extra(tmp_path, capsys, monkeypatch, no_simulation):
    monkeypatch.setitem(sys.modules, "emcee", None)  # `import emcee` fails as if not installed
    data = write_csv(tmp_path / "d.csv", [(40.0, 120.0, CONTROLLERS[0], 0.01)], std_N=4e-4)
    out = tmp_path / "out"
    assert main(["calibrate", "feather", "--data", str(data), "--fit", "modulus", "--out", str(out),
                 "--posterior"]) == 2
    assert "pip install 'featherstar[calibrate]'" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.slow
@pytest.mark.validation
def test_posterior_of_the_simulator_matches_quadrature_on_a_grid(tmp_path, e2e_rows):
    # One parameter: the exact posterior's mean and std by quadrature of exp(log L) on a fine grid
    # of E (+-6 Jacobian std, 241 points, uniform prior), an independent truth for the sampler on
    # the real likelihood. Tolerance: 2000 samples at tau ~2 steps, n_eff ~1000: the std to
    # ~2.2 % (1 sigma), the mean to ~0.03 std; checked within MC_SIGMAS of those.
    from featherstar.calibrate.readers import load_data
    from featherstar.calibrate.fit import Evaluator, Objective, fit
    from featherstar.calibrate.posterior.sampler import posterior
    from featherstar.feather import SimulationOptions
    from featherstar.model.modelfile import model_from_dict

    model = model_from_dict({"feather": {"drag_scale": TRUTH["drag_scale"]}}, None)
    opts = SimulationOptions(cycles=E2E_CYCLES)
    data = load_data([write_csv(tmp_path / "d.csv", e2e_rows, std_N=E2E_STD_N, rng=np.random.default_rng(0))])
    res = fit(data, ("modulus_gpa",), model=model, options=opts, start=[1.8])
    grid = np.linspace(res.best[0] - 6 * res.std[0], res.best[0] + 6 * res.std[0], 241)
    objective = Objective(data)
    ll = np.array([-0.5 * np.sum(objective.residuals(p) ** 2)
                   for p in Evaluator(data, ("modulus_gpa",), model, opts)(grid[:, None])])
    w = np.exp(ll - ll.max())
    w /= w.sum()
    mean = float(np.sum(w * grid))
    std = float(np.sqrt(np.sum(w * (grid - mean) ** 2)))
    post = posterior(data, ("modulus_gpa",), res, model=model, options=opts, walkers=8, samples=2000, seed=1)
    se_mean, se_std = _mc_errors(post, std)
    assert abs(post.mean[0] - mean) < MC_SIGMAS * se_mean, (post.mean, mean, se_mean)
    assert abs(post.std[0] - std) < MC_SIGMAS * se_std, (post.std, std, se_std)
