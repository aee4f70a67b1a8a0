"""TOML sweep configs: what is accepted, and bad input refused (naming key and value) before any run."""

from __future__ import annotations

import pytest
from hypothesis import given, settings, strategies as st

from featherstar.cli import main
from featherstar.hydro import AIR, ConstantDrag, TableDrag
from featherstar.sweep import load_config
from featherstar.sweep import runner as runner_mod
from featherstar.sweep.config import expand_range


def test_small_config_parses(write_toml, small_toml):
    spec = load_config(write_toml(small_toml))
    assert spec.grid.names == ("width_mm", "length_mm", "hold_s")
    assert spec.grid.shape == (2, 2, 2)
    assert spec.options.cycles == 2 and spec.options.elements == 4
    points = list(spec.grid.points(spec.options))
    assert len(points) == 8
    # Unswept parameters take the source's p* values (40 mm x 120 mm, 0.1 s rise, 0.5 s fall).
    assert points[0]["rise_s"] == 0.1 and points[0]["fall_s"] == 0.5 and points[0]["amplitude_deg"] == 40.0


def test_range_is_stop_inclusive_and_exact():
    # The paper's width grid, 15..50 step 5: eight values, the last one exactly 50.
    assert expand_range("width_mm", {"start": 15, "stop": 50, "step": 5}) == [15, 20, 25, 30, 35, 40, 45, 50]
    # 0.1 + 2 * 0.1 is 0.30000000000000004 in floating point; values are rounded to 12 digits.
    assert expand_range("rise_s", {"start": 0.1, "stop": 0.3, "step": 0.1}) == [0.1, 0.2, 0.3]


def test_aliases_scalars_options_and_drag_models(write_toml, tmp_path):
    (tmp_path / "cfd.csv").write_text("re,cn,ct\n10,3.0,0.2\n10000,2.0,0.01\n")
    spec = load_config(write_toml("""
        [grid]
        width = [20, 30]
        thickness = 0.5
        drag = ["flat_plate", "cfd", "plate"]
        [options]
        medium = "air"
        servo = true
        shape = "linear"
        [drag.cfd]
        csv = "cfd.csv"
        [drag.plate]
        cn = 2.0
        ct = 0.1
    """))
    assert spec.grid.names == ("width_mm", "drag")
    assert dict(spec.grid.fixed) == {"thickness_mm": 0.5}
    assert spec.options.medium == AIR and spec.options.servo is not None and spec.options.shape == "linear"
    assert isinstance(spec.options.drag_model("cfd"), TableDrag)
    assert spec.options.drag_model("plate") == ConstantDrag(2.0, 0.1)


@pytest.mark.parametrize("text, fragments", [
    ("[grid]\ncolour = [1, 2]\n", ["colour"]),
    ("[grid]\nwidth_mm = [20]\n[options]\nspeed = 3\n", ["speed", "3"]),
    ("[grid]\nwidth_mm = [20]\n[extra]\nx = 1\n", ["extra"]),
    ("[grid]\nwidth_mm = []\n", ["width_mm", "empty"]),
    ("[grid]\nlength_mm = {start = 140, stop = 80, step = 20}\n", ["length_mm", "empty", "140", "80"]),
    ("[grid]\nlength_mm = {start = 80, stop = 140, step = 0}\n", ["length_mm.step", "0"]),
    ("[grid]\nwidth_mm = [20, -5]\n", ["width_mm", "-5"]),
    ("[grid]\nhold_s = [-0.5]\n", ["hold_s", "-0.5"]),
    ("[grid]\nrise_s = [0]\n", ["rise_s", "0"]),
    ("[grid]\namplitude_deg = [120]\n", ["amplitude_deg", "120"]),
    ("[grid]\nelements = [3.5]\n", ["elements", "3.5"]),
    ("[grid]\nwidth_mm = [20]\n[options]\ncycles = -1\n", ["cycles", "-1"]),
    ("[grid]\nwidth_mm = [20]\n[options]\nmedium = \"oil\"\n", ["medium", "oil"]),
    ("[grid]\ndrag = [\"nope\"]\n", ["nope"]),
    ("[grid]\nwidth_mm = [20]\n[options]\ndrag = {cn = -1}\n", ["cn", "-1"]),
    ("[grid]\nwidth_mm = [20, 20]\n", ["width_mm", "distinct"]),
    ("[grid]\nwidth_mm = \"wide\"\n", ["width_mm", "wide"]),
])
def test_bad_config_refused_naming_key_and_value(write_toml, text, fragments):
    with pytest.raises(ValueError) as err:
        load_config(write_toml(text))
    for fragment in fragments:
        assert fragment in str(err.value), (fragment, str(err.value))


def test_cli_refuses_before_simulating(write_toml, tmp_path, monkeypatch, capsys):
    def forbidden(*args, **kwargs):  # pragma: no cover - reaching it is the failure
        raise AssertionError("a simulation started despite bad input")

    monkeypatch.setattr(runner_mod, "simulate_chunk", forbidden)
    out = tmp_path / "out"
    path = write_toml("[grid]\nwidth_mm = [20, -5]\nlength_mm = [80]\n")
    code = main(["sweep", "--config", str(path), "--out", str(out), "--json"])
    assert code == 2
    err = capsys.readouterr().err
    assert "width_mm" in err and "-5" in err
    assert not out.exists(), "nothing may be written for a refused config"


@settings(max_examples=200, deadline=None, derandomize=True)
@given(start=st.floats(0.001, 1000), step=st.floats(0.001, 100), n=st.integers(1, 200))
def test_range_property_count_ends_and_spacing(start, step, n):
    stop = start + (n - 1) * step
    values = expand_range("x", {"start": start, "stop": stop, "step": step})
    assert len(values) == n
    assert values[0] == pytest.approx(start, rel=1e-9)
    assert values[-1] == pytest.approx(stop, rel=1e-9, abs=1e-9)
    assert all(b > a for a, b in zip(values, values[1:]))


def test_every_sweepable_parameter_reaches_the_simulator(write_toml, tmp_path):
    """Each of the ten parameters, swept in a TOML grid, lands in the simulator's objects in SI, is a
    dimension of the Dataset, and gives the result of simulating those objects directly."""
    import math

    import numpy as np

    from featherstar.feather import FeatherParams, simulate
    from featherstar.hydro import ConstantDrag
    from featherstar.stroke import Stroke
    from featherstar.sweep import ResultStore, build_dataset, run_sweep
    from featherstar.design.parameters import PARAMETERS
    from featherstar.sweep.runner import iter_tasks
    from featherstar.sweep.schema import row_key

    spec = load_config(write_toml("""
        [grid]
        width = [25]
        length = [90]
        thickness = [0.3]
        modulus = [1.5]
        elements = [3]
        rise = [0.2]
        fall = [0.7]
        hold = [0.25]
        amplitude = [30]
        drag = ["plate"]
        [options]
        cycles = 1
        shape = "linear"
        [drag.plate]
        cn = 1.8
        ct = 0.05
    """))
    assert set(spec.grid.names) == set(PARAMETERS)
    [(task, opts)] = list(iter_tasks(spec))
    # Hand-converted from the edge units written above.
    feather = FeatherParams(width=0.025, length=0.09, thickness=0.0003, youngs_modulus=1.5e9, elements=3)
    stroke = Stroke(rise=0.2, fall=0.7, hold=0.25, amplitude=math.radians(30.0), shape="linear")
    assert task.feather == feather and task.stroke == stroke
    assert opts.drag == ConstantDrag(1.8, 0.05) and opts.cycles == 1
    assert task.key == row_key(feather, stroke, opts)
    with ResultStore(tmp_path / "store.sqlite") as store:
        run_sweep(spec, store)
        ds = build_dataset(spec, store)
    assert set(ds.mean_thrust.dims) == set(PARAMETERS) and ds.mean_thrust.size == 1
    one = simulate(feather, stroke, opts)
    assert float(ds.mean_thrust.squeeze()) == float(one.mean_thrust)
    np.testing.assert_array_equal(ds.cycle_mean_thrust.values.ravel(), one.cycle_mean_thrust.values)


@pytest.mark.parametrize("text, fragments", [
    ("[grid]\nthickness_mm = [0.4, -0.1]\n", ["thickness_mm", "-0.1"]),
    ("[grid]\nmodulus = [0]\n", ["modulus_gpa", "0"]),
    ("[grid]\nfall_s = {start = -1, stop = 1, step = 0.5}\n", ["fall_s", "-1"]),
    ("[grid]\nwidth_mm = [20]\n[options]\nservo = {stall_torque = -1}\n", ["stall_torque", "-1"]),
    ("[grid]\nwidth_mm = [20]\n[options]\nsamples_per_cycle = 2\n", ["samples_per_cycle", "2"]),
    ("[grid]\nwidth_mm = [20]\n[drag.x]\ncn = 1\nspeed = 2\n", ["drag.x", "speed"]),
    ("[grid]\nlength_mm = {start = 80, stop = 140}\n", ["length_mm", "step"]),
])
def test_more_bad_values_refused_naming_key_and_value(write_toml, text, fragments):
    with pytest.raises(ValueError) as err:
        load_config(write_toml(text))
    for fragment in fragments:
        assert fragment in str(err.value), (fragment, str(err.value))
