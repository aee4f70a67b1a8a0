"""featherstar optimize: search space, store-backed evaluation, CMA-ES loop, servo constraints."""

from __future__ import annotations

import json

import numpy as np
import pytest

from featherstar.cli import main
from featherstar.optimize import Constraints, SearchSpace, optimize
from featherstar.optimize import cmaes as cmaes_mod
from featherstar.optimize.objective import PENALTY_N, evaluate, feasible, score
from featherstar.stroke import ServoModel
from featherstar.sweep import ResultStore, SweepOptions

FAST = SweepOptions(cycles=2, elements=4)


def test_space_defaults_round_trip_and_refusals():
    space = SearchSpace.default()
    assert space.names == ("width_mm", "length_mm", "rise_s", "fall_s", "hold_s")
    assert space.decode([0, 1, 0, 1, 0.5]) == {"width_mm": 15, "length_mm": 140, "rise_s": 0.1, "fall_s": 1.0,
                                                "hold_s": 0.5}
    p = {"width_mm": 32.5, "length_mm": 130, "rise_s": 0.2, "fall_s": 0.75, "hold_s": 0.25}
    assert space.decode(space.encode(p)) == p
    wide = SearchSpace.default(("amplitude_deg", "thickness_mm"), {"width_mm": (20, 30)})
    assert wide.names[-2:] == ("amplitude_deg", "thickness_mm") and wide.bounds[0].high == 30
    with pytest.raises(ValueError, match="amplitude_deg.*40"):
        SearchSpace.default(("amplitude_deg",), {"amplitude_deg": (10, 60)})
    with pytest.raises(ValueError, match="low must be < high"):
        SearchSpace.default(overrides={"width_mm": (30, 20)})
    with pytest.raises(ValueError, match="-5"):
        SearchSpace.default(overrides={"width_mm": (-5, 20)})
    with pytest.raises(ValueError, match="colour"):
        SearchSpace.default(overrides={"colour": (1, 2)})


def _fake_evaluate(target: dict, reach_limit_width: float | None = None):
    """A stand-in for the simulator: thrust = 0.03 - sum of squared unit-cube distances to target."""
    space = SearchSpace.default()

    def fake(points, options, store):
        rows = []
        for p in points:
            d = space.encode(p) - space.encode(target)
            reach = 1.0 if reach_limit_width is None or p["width_mm"] <= reach_limit_width else 0.8
            rows.append(dict(status="ok", mean_thrust=0.03 - float(d @ d) * 0.01, periodic=True, reach=reach,
                             peak_torque=0.01))
        return rows, 0

    return fake


def test_cma_es_finds_a_known_optimum(monkeypatch, tmp_path):
    target = {"width_mm": 37.0, "length_mm": 95.0, "rise_s": 0.3, "fall_s": 0.6, "hold_s": 0.2}
    monkeypatch.setattr(cmaes_mod, "evaluate", _fake_evaluate(target))
    with ResultStore(tmp_path / "s.sqlite") as store:
        res = optimize(SearchSpace.default(), FAST, store, evaluations=800, popsize=10, seed=3)
    assert res.evaluations <= 800
    # Tolerance: 1 % of each range; a quadratic bowl this size converges well within 80 generations.
    for name, (lo, hi) in {"width_mm": (15, 50), "length_mm": (80, 140), "rise_s": (0.1, 0.5),
                           "fall_s": (0.5, 1.0), "hold_s": (0, 1)}.items():
        assert abs(res.best[name] - target[name]) < 0.01 * (hi - lo), name
    assert all(np.diff(res.history) >= 0), "best-so-far never gets worse"


def test_servo_constraint_keeps_the_search_feasible(monkeypatch, tmp_path):
    # The unconstrained optimum is at width 48 mm, but designs wider than 40 mm cannot follow the
    # stroke (reach 0.8 < 0.95): the best feasible design sits at the 40 mm boundary.
    target = {"width_mm": 48.0, "length_mm": 100.0, "rise_s": 0.2, "fall_s": 0.7, "hold_s": 0.1}
    monkeypatch.setattr(cmaes_mod, "evaluate", _fake_evaluate(target, reach_limit_width=40.0))
    options = SweepOptions(cycles=2, elements=4, servo=ServoModel())
    with ResultStore(tmp_path / "s.sqlite") as store:
        res = optimize(SearchSpace.default(), options, store, evaluations=480, popsize=12, seed=2)
    assert res.best["feasible"] and res.best["width_mm"] <= 40.0
    assert res.best["width_mm"] > 38.0


def test_score_penalties():
    ok = dict(status="ok", mean_thrust=0.02, reach=1.0, peak_torque=0.01)
    servo = SweepOptions(servo=ServoModel())
    c = Constraints(0.95)
    assert score(ok, SweepOptions(), c) == -0.02
    assert score(ok | {"reach": 0.90}, SweepOptions(), c) == -0.02, "no servo, no constraint"
    assert score(ok | {"reach": 0.90}, servo, c) == pytest.approx(-0.02 + PENALTY_N * 0.05)
    stall = servo.servo.stall_torque
    assert score(ok | {"peak_torque": 1.5 * stall}, servo, c) == pytest.approx(-0.02 + PENALTY_N * 0.5)
    assert score(ok | {"status": "diverged", "mean_thrust": float("nan")}, servo, c) == PENALTY_N
    with pytest.raises(ValueError, match="reach"):
        Constraints(1.5)


def test_evaluate_reuses_the_store_and_a_seeded_rerun_computes_nothing(tmp_path):
    base = FAST.defaults()
    points = [base | {"width_mm": w} for w in (20.0, 30.0, 20.0)]
    with ResultStore(tmp_path / "s.sqlite") as store:
        rows, computed = evaluate(points, FAST, store)
        assert computed == 2 and rows[0]["mean_thrust"] == rows[2]["mean_thrust"]
        assert evaluate(points, FAST, store)[1] == 0
        first = optimize(SearchSpace.default(), FAST, store, evaluations=16, popsize=8, seed=5)
        again = optimize(SearchSpace.default(), FAST, store, evaluations=16, popsize=8, seed=5)
    assert first.computed == 16 and again.computed == 0 and again.best == first.best


def test_cli_json_compares_with_the_grid(tmp_path, capsys):
    args = ["optimize", "--cycles", "1", "--elements", "2", "--evaluations", "16", "--popsize", "8",
            "--store", str(tmp_path / "s.sqlite"), "--json", "--quiet", "--start", "grid"]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["evaluations"] == 16 and out["grid_best"]["computed"] == 384
    for key in ("width_mm", "length_mm", "rise_s", "fall_s", "hold_s", "mean_thrust_N"):
        assert key in out["best"] and key in out["grid_best"]
    g, b = out["grid_best"]["mean_thrust_N"], out["best"]["mean_thrust_N"]
    assert out["improvement_over_grid_percent"] == pytest.approx(100 * (b - g) / abs(g))
    assert main(["optimize", "--bound", "width_mm=20", "--store", str(tmp_path / "x.sqlite")]) == 2
    assert "width_mm=20" in capsys.readouterr().err


def test_feasible_is_the_optimisers_own_test():
    """The grid comparison's filter agrees with Constraints.violation == 0 on every design, the
    stall-torque limit included (reach alone would let a stalled design win the grid)."""
    import xarray as xr

    servo = SweepOptions(servo=ServoModel())
    stall = servo.servo.stall_torque
    reach = np.array([1.0, 0.96, 0.94, 1.0, 1.0, np.nan])
    torque = np.array([0.1, 0.1, 0.1, 1.2 * stall, stall, np.nan])
    thrust = np.array([0.01, 0.02, 0.03, 0.04, 0.015, np.nan])
    ds = xr.Dataset({"mean_thrust": ("d", thrust), "reach": ("d", reach), "peak_torque": ("d", torque)})
    c = Constraints(0.95)
    got = feasible(ds, servo, c).values.tolist()
    assert got == [True, True, False, False, True, False]
    for i in range(5):
        row = dict(status="ok", mean_thrust=thrust[i], reach=reach[i], peak_torque=torque[i])
        assert got[i] == (c.violation(row, servo) == 0.0), i
    assert feasible(ds, SweepOptions(), c).values.tolist() == [True] * 5 + [False], "no servo, no constraint"


def test_cli_refuses_bad_settings_before_simulating(tmp_path, capsys, monkeypatch):
    from featherstar.optimize import objective as objective_mod
    from featherstar.sweep import runner as runner_mod

    def forbidden(*args, **kwargs):  # pragma: no cover - reaching it is the failure
        raise AssertionError("a simulation started despite bad input")

    monkeypatch.setattr(runner_mod, "simulate_chunk", forbidden)
    monkeypatch.setattr(objective_mod, "simulate_chunk", forbidden)
    store = tmp_path / "s.sqlite"
    for args, fragment in ((["--evaluations", "4"], "got 4"), (["--popsize", "1"], "got '1'"),
                           (["--seed", "0"], "--seed: expected an integer in [1, 4294967295], got '0'"),
                           (["--sigma0", "0.9"], "got 0.9"), (["--min-reach", "1.5"], "got 1.5"),
                           (["--start", "grid", "--compare", "none"], "--start grid needs --compare paper"),
                           (["--bound", "hold_s=-1:1"], "-1")):
        assert main(["optimize", "--store", str(store), "--json", "-q", *args]) == 2, args
        err = capsys.readouterr().err
        assert fragment in err, (args, err)
    assert not store.exists()


def test_a_diverged_best_is_not_called_feasible(monkeypatch, tmp_path):
    nan = float("nan")

    def all_diverged(points, options, store):
        return [dict(status="diverged", mean_thrust=nan, periodic=False, reach=nan, peak_torque=nan)
                for _ in points], 0

    monkeypatch.setattr(cmaes_mod, "evaluate", all_diverged)
    with ResultStore(tmp_path / "s.sqlite") as store:
        res = optimize(SearchSpace.default(), SweepOptions(servo=ServoModel()), store, evaluations=8, popsize=4)
    assert res.best["feasible"] is False and all(np.isnan(res.history))


# Under a posterior -------------------------------------------------------------------------------

def test_score_draws_is_the_expected_thrust_with_the_worst_violation():
    from featherstar.optimize.objective import score_draws

    ok = dict(status="ok", mean_thrust=0.02, reach=1.0, peak_torque=0.01)
    servo = SweepOptions(servo=ServoModel())
    c = Constraints(0.95)
    rows = [ok, ok | {"mean_thrust": 0.04}, ok | {"mean_thrust": 0.03}]
    assert score_draws(rows, [SweepOptions()] * 3, c) == pytest.approx(-0.03)
    short = [ok, ok | {"reach": 0.90}, ok | {"reach": 0.85}]
    assert score_draws(short, [servo] * 3, c) == pytest.approx(-0.02 + PENALTY_N * 0.10)  # the worst draw
    assert score_draws(rows + [ok | {"status": "diverged", "mean_thrust": float("nan")}], [servo] * 4, c) == PENALTY_N


def test_cma_es_under_draws_finds_the_optimum_of_the_expected_thrust(monkeypatch, tmp_path):
    # Three draws whose own optima lie apart in width (25, 35, 45 mm): the expected thrust (a sum
    # of equal quadratic bowls) peaks at their mean, 35 mm, which no single draw's search would
    # report with its spread.
    space = SearchSpace.default()
    centre = {"width_mm": 35.0, "length_mm": 95.0, "rise_s": 0.3, "fall_s": 0.6, "hold_s": 0.2}
    targets = [centre | {"width_mm": w} for w in (25.0, 35.0, 45.0)]

    def fake(points, draws, store):
        out = []
        for p in points:
            rows = []
            for k in range(len(draws)):
                d = space.encode(p) - space.encode(targets[k])
                rows.append(dict(status="ok", mean_thrust=0.03 - float(d @ d) * 0.01, periodic=True, reach=1.0,
                                 peak_torque=0.01))
            out.append(rows)
        return out, 0

    monkeypatch.setattr(cmaes_mod, "evaluate_draws", fake)
    with ResultStore(tmp_path / "s.sqlite") as store:
        res = optimize(space, FAST, store, evaluations=800, popsize=10, seed=3, draws=[FAST] * 3)
    assert abs(res.best["width_mm"] - 35.0) < 0.35 and res.best["draws"] == 3
    # At the optimum the draws' thrusts differ by the bowls' offsets: std > 0, min below the mean.
    assert res.best["thrust_std_N"] > 0 and res.best["thrust_min_N"] < res.best["mean_thrust_N"]


def test_cli_under_a_posterior_of_equal_rows_is_the_plain_search(tmp_path, capsys):
    # Two posterior rows equal to the default modulus: every (candidate, draw) is the plain
    # search's design (same store key), so the posterior search after a plain one simulates
    # nothing and finds the same best with zero spread.
    model = tmp_path / "model.toml"
    model.write_text('schema = "featherstar-model-1"\n[posterior]\nnames = ["modulus_gpa"]\n'
                     'samples = [[1.3], [1.3]]\n', encoding="utf-8")
    store = tmp_path / "s.sqlite"
    base = ["optimize", "--cycles", "1", "--elements", "2", "--evaluations", "16", "--popsize", "8",
            "--compare", "none", "--store", str(store), "--json", "--quiet"]
    assert main(base) == 0
    plain = json.loads(capsys.readouterr().out)
    assert main([*base, "--model-file", str(model)]) == 0
    post = json.loads(capsys.readouterr().out)
    assert post["computed"] == 0 and post["posterior"]["draws"] == 2 and post["posterior"]["rows"] == 2
    assert post["best"]["mean_thrust_N"] == plain["best"]["mean_thrust_N"]
    assert post["best"]["thrust_std_N"] == 0.0 and post["best"]["draws"] == 2
    assert main([*base, "--posterior-draws", "4"]) == 2
    assert "--posterior-draws needs a --model-file with a [posterior]" in capsys.readouterr().err


@pytest.mark.parametrize("bound, named", [("width_mm=-1:50", "width_mm must be > 0 mm, got -1.0"),
                                          ("foo=1:2", "cannot optimise 'foo'"),
                                          ("width_mm=50:20", "low must be < high")])
def test_a_bad_bound_names_the_flag_and_its_text(capsys, bound, named):
    from featherstar.cli import main

    assert main(["optimize", "--bound", bound, "--evaluations", "16"]) == 2
    err = capsys.readouterr().err
    assert f"--bound {bound!r}: " in err and named in err and "Traceback" not in err
