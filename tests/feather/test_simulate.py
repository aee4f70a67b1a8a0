"""Unit tests of the feather simulator's interface: batching, outputs, errors, servo, CLI."""

import importlib
import json
import math
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

from featherstar.errors import SimulationDiverged
from featherstar.feather import FeatherParams, simulate
from featherstar.hydro import AIR, VACUUM, ConstantDrag, TableDrag
from featherstar.stroke import ServoModel, Stroke, stroke_angle

P_STAR = FeatherParams(0.04, 0.12)
C1 = Stroke.from_deg(0.1, 0.5, 0.0)


def test_batched_results_equal_one_at_a_time():
    feathers = [FeatherParams(0.02, 0.08), FeatherParams(0.04, 0.12), FeatherParams(0.05, 0.14, elements=6)]
    strokes = [Stroke.from_deg(0.1, 0.5, 0.0), Stroke.from_deg(0.5, 1.0, 0.5), Stroke.from_deg(0.1, 1.0, 1.0)]
    batch = simulate(feathers, strokes, cycles=3)
    for i, (f, s) in enumerate(zip(feathers, strokes)):
        one = simulate(f, s, cycles=3)
        np.testing.assert_array_equal(batch.cycle_mean_thrust.values[i], one.cycle_mean_thrust.values)
        np.testing.assert_array_equal(batch.thrust.values[i], one.thrust.values)


def test_one_design_dataset_is_the_batch_dataset_at_design_0():
    # simulate builds one design's Dataset directly; it must be what selecting design 0 of the
    # same run's batch Dataset gives: every variable, coordinate, attribute and dtype.
    sim = importlib.import_module("featherstar.feather.simulate")
    for opts in (sim.SimulationOptions(cycles=2), sim.SimulationOptions(cycles=2, servo=ServoModel(), inflow=0.01)):
        fl, sl, speeds, single, raw = sim._run_designs(P_STAR, C1, opts, None)
        assert single
        batch = sim._to_dataset(fl, sl, opts, raw, speeds).isel(design=0).set_xindex("time")
        one = simulate(P_STAR, C1, opts)
        xr.testing.assert_identical(one, batch)
        assert {k: v.dtype for k, v in one.variables.items()} == {k: v.dtype for k, v in batch.variables.items()}


def test_one_stroke_broadcasts_over_many_feathers():
    ds = simulate([FeatherParams(0.02, 0.08), P_STAR], C1, cycles=2)
    assert ds.sizes["design"] == 2
    assert np.all(ds.rise.values == 0.1)


def test_outputs_have_documented_shapes_and_units():
    ds = simulate(P_STAR, C1, cycles=3, samples_per_cycle=50)
    assert ds.root_force.dims == ("sample", "axis")
    assert ds.thrust.shape == (150,)
    assert ds.cycle_mean_thrust.shape == (3,)
    assert ds.shape.shape == (50, 12, 2)  # frames x (pivot, 10 springs, tip) x (x, z)
    assert ds.thrust.attrs["units"] == "N"
    # The tip's reach never exceeds the feather's length.
    reach = np.hypot(ds.shape.values[:, -1, 0], ds.shape.values[:, -1, 1])
    assert np.all(reach <= 0.12 + 1e-12)
    # The root follows the command exactly without a servo model (the stroke evaluated apart).
    np.testing.assert_allclose(ds.root_angle.values, stroke_angle(C1, ds.time.values), atol=1e-12)
    np.testing.assert_allclose(ds.commanded_angle.values, stroke_angle(C1, ds.time.values), atol=1e-12)
    assert float(ds.mean_thrust) == float(ds.cycle_mean_thrust[-1])


def test_commanded_angle_is_the_stroke_and_a_servo_lags_it():
    """With a servo the commanded angle is still the stroke's (evaluated apart), and the root lags it."""
    ds = simulate(P_STAR, C1, cycles=2, samples_per_cycle=20, servo=ServoModel())
    np.testing.assert_allclose(ds.commanded_angle.values, stroke_angle(C1, ds.time.values), atol=1e-12)
    assert np.abs(ds.root_angle.values - ds.commanded_angle.values).max() > 1e-3


def test_cycle_means_are_the_time_average_of_the_thrust_samples():
    ds = simulate(P_STAR, C1, cycles=2, samples_per_cycle=400)
    last = ds.thrust.values[400:]
    t = ds.time.values[400:]
    # Samples sit at step starts, evenly in steps, not in time (the rise's steps are shorter
    # than the fall's), so weight each by the time to the next. Left rectangle rule on 400
    # samples vs the kernel's exact RK4 quadrature; the cosine stroke's jumps in acceleration
    # make the thrust jump, an O(1/400) error: 1 %. (A plain mean is off by 2 % here.)
    weights = np.diff(np.append(t, 2 * float(ds.period)))
    assert np.sum(last * weights) / float(ds.period) == pytest.approx(float(ds.mean_thrust), rel=0.01)


def test_servo_model_explains_controller_1_missing_40_degrees():
    # SPEC part C: with controller 1 (0.1 s rise, no hold) the servo did not reach 40 deg. An
    # MG996R-class servo turns 40 deg in 0.11 s at best, so it cannot follow a 0.1 s cosine ramp.
    servo = ServoModel()
    fast = simulate(P_STAR, C1, cycles=3, servo=servo)
    slow = simulate(P_STAR, Stroke.from_deg(0.5, 1.0, 1.0), cycles=3, servo=servo)
    assert math.degrees(float(fast.root_angle.max())) < 39.0  # 38.7 deg with the MG996R defaults
    assert math.degrees(float(slow.root_angle.max())) > 39.9  # the 1 s hold lets it catch up
    exact = simulate(P_STAR, C1, cycles=3)
    assert float(fast.mean_thrust) < float(exact.mean_thrust)


def test_media_order_thrust():
    water = float(simulate(P_STAR, C1, cycles=4).mean_thrust)
    air = float(simulate(P_STAR, C1, cycles=4, medium=AIR).mean_thrust)
    vacuum = simulate(P_STAR, C1, cycles=2, medium=VACUUM)
    # Air is 830 times lighter than water: its drag and added mass nearly vanish, leaving the
    # plastic's own inertial loads (centripetal pull along the inclined feather).
    assert water > 10 * abs(air)
    assert np.all(np.isfinite(vacuum.thrust.values))


def test_drag_table_equal_to_constants_gives_the_same_thrust():
    table = TableDrag(abscissa=(1.0, 1e6), cn=(1.8, 1.8), ct=(0.1, 0.1))
    a = simulate(P_STAR, C1, cycles=2, drag=table)
    b = simulate(P_STAR, C1, cycles=2, drag=ConstantDrag(1.8, 0.1))
    assert float(a.mean_thrust) == pytest.approx(float(b.mean_thrust), rel=1e-12)


@pytest.mark.parametrize("kwargs, match", [
    (dict(width=0.0, length=0.1), "width"),
    (dict(width=0.04, length=-0.1), "length"),
    (dict(width=float("nan"), length=0.1), "width"),
    (dict(width=0.04, length=0.1, elements=1), "elements"),
    (dict(width=0.04, length=0.1, thickness=0), "thickness"),
])
def test_bad_feather_is_refused_naming_the_value(kwargs, match):
    with pytest.raises(ValueError, match=match):
        FeatherParams(**kwargs)


@pytest.mark.parametrize("args, match", [
    ((0.0, 0.5, 0.0), "rise"), ((0.1, -1.0, 0.0), "fall"), ((0.1, 0.5, -0.1), "hold"),
    ((0.1, 0.5, 0.0, 91.0), "amplitude"), ((0.1, 0.5, 0.0, -1.0), "amplitude"),
])
def test_bad_stroke_is_refused_naming_the_value(args, match):
    with pytest.raises(ValueError, match=match):
        Stroke.from_deg(*args)


def test_bad_options_are_refused():
    with pytest.raises(ValueError, match="cycles"):
        simulate(P_STAR, C1, cycles=0)
    with pytest.raises(ValueError, match="time-step scale"):
        simulate(P_STAR, C1, dt_scale=2.0)
    with pytest.raises(ValueError, match="equal lengths"):
        simulate([P_STAR] * 2, [C1] * 3)


def test_divergence_is_reported_not_returned_as_nan(monkeypatch):
    # Ten times past RK4's stability limit (the plan's step rule) the state blows up; the caller gets an exception.
    module = importlib.import_module("featherstar.feather.plan")
    monkeypatch.setattr(module, "STABILITY_FRACTION", 10.0)
    monkeypatch.setattr(module, "STEPS_PER_RAMP", 1)
    with pytest.raises(SimulationDiverged, match="diverged"):
        simulate(FeatherParams(0.015, 0.08), Stroke.from_deg(1.0, 1.0, 0.0), cycles=2, integrator="rk4")


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "featherstar", *args], capture_output=True, text=True, timeout=300)


def test_cli_thrust_json_and_errors():
    out = _cli("feather", "thrust", "--width-mm", "40", "--length-mm", "120", "--rise", "0.1", "--fall", "0.5",
               "--hold", "0", "--cycles", "3", "--cn", "2.0", "--ct", "0.05", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert len(data["cycle_mean_thrust_N"]) == 3
    assert data["mean_thrust_N"] == data["cycle_mean_thrust_N"][-1]
    direct = simulate(P_STAR, C1, cycles=3, drag=ConstantDrag(2.0, 0.05))
    assert data["mean_thrust_N"] == pytest.approx(float(direct.mean_thrust), rel=1e-12)
    bad = _cli("feather", "thrust", "--width-mm", "40", "--length-mm", "120", "--rise", "-0.1", "--fall", "0.5",
               "--hold", "0")
    assert bad.returncode == 2 and "-0.1" in bad.stderr and "rise" in bad.stderr


def test_cli_modes_and_sag_json():
    modes = json.loads(_cli("feather", "modes", "--width-mm", "40", "--length-mm", "120", "--medium", "vacuum",
                            "--json").stdout)
    f = modes["frequencies_Hz"]
    assert f == sorted(f) and len(f) >= 3
    sag = json.loads(_cli("feather", "sag", "--width-mm", "40", "--length-mm", "120", "--medium", "air",
                          "--json").stdout)
    assert sag["tip_deflection_m"] > 0  # sags down in air
    bad = _cli("feather", "modes", "--width-mm", "40", "--length-mm", "120", "--medium", "oil")
    assert bad.returncode == 2 and "oil" in bad.stderr


def test_cli_animate_writes_a_gif(tmp_path):
    out = tmp_path / "stroke.gif"
    res = _cli("feather", "animate", "--width-mm", "40", "--length-mm", "120", "--rise", "0.1", "--fall", "0.5",
               "--hold", "0", "--cycles", "1", "--out", str(out))
    assert res.returncode == 0, res.stderr
    assert out.read_bytes()[:6] in (b"GIF89a", b"GIF87a")


def test_long_runs_stay_periodic_without_phase_glitches():
    # Regression: the stroke phase used to be found from t mod period, and rounding put some
    # step starts (e.g. t = 30 x 1.1 s) into the previous segment, kicking the chain with the
    # wrong root acceleration. The integrator now steps segment by segment: a settled design
    # repeats its cycle mean to 1e-6 for as long as it runs.
    ds = simulate(FeatherParams(0.05, 0.14), Stroke.from_deg(0.1, 1.0, 0.0), cycles=32)
    tail = ds.cycle_mean_thrust.values[-8:]
    np.testing.assert_allclose(tail, tail[-1], rtol=1e-6)


def test_balanced_lanes_deal_every_design_once_in_lanes_of_about_equal_cost():
    # The longest-processing-time rule: a permutation of the designs, cut into lanes whose totals
    # lie within 4/3 of the best possible split (here the mean lane total bounds it from below).
    from featherstar.feather.kernel import balanced_lanes

    rng = np.random.default_rng(3)
    costs = rng.uniform(1.0, 10.0, 97)
    for count in (1, 2, 3, 16):
        order, lanes = balanced_lanes(costs, count)
        assert sorted(order.tolist()) == list(range(costs.size))
        assert lanes[0] == 0 and lanes[-1] == costs.size and len(lanes) == count + 1
        totals = [costs[order[a:b]].sum() for a, b in zip(lanes[:-1], lanes[1:])]
        assert max(totals) <= 4 / 3 * max(costs.sum() / count, costs.max())
    # The grid's ordering (widths outer) gave a static split 55 / 45; dealt lanes are within 1 %.
    grid = np.repeat([3.0, 2.0], 50)
    order, lanes = balanced_lanes(grid, 2)
    a, b = grid[order[:lanes[1]]].sum(), grid[order[lanes[1]:]].sum()
    assert abs(a - b) / (a + b) < 0.01
    order, lanes = balanced_lanes(costs[:2], 8)  # more threads than designs: one lane per design
    assert len(lanes) == 3


def test_simulate_figures_equal_the_datasets_variables():
    # The sweep's store rows come from simulate_figures (no Dataset); each figure is simulate's own.
    from featherstar.feather import SimulationOptions
    from featherstar.feather.simulate import simulate_figures

    feathers = [FeatherParams(0.02, 0.08), FeatherParams(0.04, 0.12)]
    strokes = [Stroke.from_deg(0.1, 0.5, 0.0), Stroke.from_deg(0.5, 1.0, 0.5)]
    opts = SimulationOptions(cycles=3)
    ds = simulate(feathers, strokes, opts)
    fig = simulate_figures(feathers, strokes, opts)
    for name in ("mean_thrust", "mean_servo_power", "remaining_drift", "periodic", "peak_force", "peak_thrust",
                 "cycle_mean_thrust"):
        np.testing.assert_array_equal(fig[name], ds[name].values, err_msg=name)
    last = slice(-opts.samples_per_cycle, None)
    np.testing.assert_array_equal(fig["peak_torque"], np.abs(ds.root_torque.values[:, last]).max(axis=1))
    np.testing.assert_array_equal(fig["peak_angle"], ds.root_angle.values[:, last].max(axis=1))
