"""Fits against data of a known truth: the simulator's own numbers (closed loop), noisy draws
(interval coverage), and an unidentifiable pair."""

from __future__ import annotations

import json

import numpy as np
import pytest

from calibrate_helpers import CYCLES, GEOMETRIES, CONTROLLERS, TRUTH, simulator_csv_rows, write_csv
from featherstar.calibrate.readers import load_data
from featherstar.calibrate.fit import fit
from featherstar.cli import main
from featherstar.feather import SimulationOptions

OPTS = SimulationOptions(cycles=CYCLES)
#: Closed loop: the fit's optimum is the truth up to least_squares' tolerances and the forward
#: differences' noise, far below 1e-4 (issue 9's bound).
CLOSED_LOOP_TOL = 1e-4


@pytest.fixture(scope="module")
def truth_rows():
    # 3 geometries x 2 controllers keep CI short; two parameters need no more.
    return simulator_csv_rows(TRUTH, GEOMETRIES[::2], CONTROLLERS[:3:2])


def test_noise_free_closed_loop_returns_the_truth(tmp_path, truth_rows, capsys):
    data = write_csv(tmp_path / "truth.csv", truth_rows, std_N=4e-4)
    out = tmp_path / "fit"
    assert main(["calibrate", "feather", "--data", str(data), "--fit", "modulus,drag_scale", "--out", str(out),
                 "--cycles", str(CYCLES), "--json", "--no-figures"]) == 0
    res = json.loads(capsys.readouterr().out)
    for name, v in TRUTH.items():
        assert abs(res["fitted"][name] - v) <= CLOSED_LOOP_TOL * v, res["fitted"]
    assert res["converged"] and res["unidentifiable"] is None
    text = (out / "model.toml").read_text()
    assert "sha256" in text and 'source = "fitted"' in text
    # the model file reproduces the data
    assert main(["compare", "thrust", "--data", str(data), "--out", str(tmp_path / "cmp"), "--cycles", str(CYCLES),
                 "--model-file", str(out / "model.toml"), "--json", "--no-figures"]) == 0
    cmp = json.loads(capsys.readouterr().out)
    assert all(abs(d["ratio"] - 1) < 1e-6 for d in cmp["designs"])
    assert cmp["rank_agreement"]["spearman"] == pytest.approx(1.0)


def test_resume_uses_the_evaluated_points(tmp_path, truth_rows):
    data = load_data([write_csv(tmp_path / "truth.csv", truth_rows, std_N=4e-4)])
    cache = tmp_path / "evaluations.jsonl"
    first = fit(data, ("modulus_gpa",), options=OPTS, cache=cache, start=[1.7])
    again = fit(data, ("modulus_gpa",), options=OPTS, cache=cache, start=[1.7])
    assert first.simulations > 0 and again.simulations == 0
    assert again.best[0] == pytest.approx(first.best[0], rel=1e-12)


def test_one_design_cannot_separate_modulus_and_drag(tmp_path, truth_rows):
    # One mean thrust, two parameters: the Jacobian has rank 1 and the fit must say so.
    data = load_data([write_csv(tmp_path / "one.csv", truth_rows[:1], std_N=4e-4)])
    res = fit(data, ("modulus_gpa", "drag_scale"), options=OPTS, start=[1.5, 1.0])
    assert not res.identifiable.any()
    assert "rank-deficient" in res.unidentifiable_reason
    assert res.fitted() == {"modulus_gpa": None, "drag_scale": None}


def _coverage_draws(tmp_path, truth_rows, seeds):
    """The fewest draws, over the two parameters, whose 95 % interval covers the truth."""
    covered = np.zeros(2, int)
    for seed in seeds:
        rng = np.random.default_rng(seed)
        data = load_data([write_csv(tmp_path / f"noisy{seed}.csv", truth_rows, std_N=4e-4, rng=rng)])
        res = fit(data, ("modulus_gpa", "drag_scale"), options=OPTS, start=[1.8, 1.2])
        inside = [abs(v - TRUTH[n]) <= 1.96 * s for n, v, s in zip(res.names, res.best, res.std)]
        covered += inside
    return int(covered.min())


def test_interval_covers_the_truth_few_draws(tmp_path, truth_rows):
    # CI: 3 seeded draws (a 95 % interval misses 2 of 3 with probability 0.7 %; seeds fixed).
    assert _coverage_draws(tmp_path, truth_rows, range(3)) >= 2


@pytest.mark.slow
def test_interval_covers_the_truth_20_draws(tmp_path, truth_rows):
    # issue 9: the 95 % interval covers the truth in >= 17 of 20 seeded noise draws.
    assert _coverage_draws(tmp_path, truth_rows, range(20)) >= 17
