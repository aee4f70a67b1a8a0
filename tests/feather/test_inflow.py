"""A feather in a stream against its thrust (SimulationOptions.inflow), against independent truths:
the closed-form drag of a rigid plate, the reconfiguration of a flexible plate (Vogel exponent),
an independently written chain model's thrust-speed table, and continuity through U = 0."""

import dataclasses
import json
import math

import numpy as np
import pytest
import xarray as xr

from featherstar.cli import main
from featherstar.design.key import design_key
from featherstar.feather import FeatherParams, SimulationOptions, simulate
from featherstar.feather.curve import speed_range, thrust_speed_curve, zero_thrust_speed
from featherstar.hydro import WATER, ConstantDrag
from featherstar.stroke import Stroke

#: No stroke: the root holds the feather flat, face-on to the stream.
STILL = Stroke(rise=0.5, fall=0.5, hold=0.5, amplitude=0.0)
PLATE = dict(width=0.04, length=0.12, density=WATER.density)  # neutrally buoyant: no sag
QUIET = SimulationOptions(cycles=3, drag=ConstantDrag(2.0, 0.0), gravity=0.0)


@pytest.mark.parametrize("speed", [0.05, -0.05, 0.4])
def test_rigid_plate_feels_half_rho_cn_a_u_squared(speed):
    """A very stiff plate held face-on in a stream: drag 1/2 rho C_n A U|U| against the stream."""
    plate = FeatherParams(youngs_modulus=1e13, **PLATE)
    ds = simulate(plate, STILL, QUIET, inflow=speed)
    exact = -0.5 * WATER.density * 2.0 * plate.width * plate.length * speed * abs(speed)
    assert float(ds.mean_thrust) == pytest.approx(exact, rel=1e-5)
    assert abs(float(ds.mean_servo_power)) < 1e-12  # a root that does not turn does no work


def test_flexible_plate_reconfigures_with_the_vogel_exponent():
    """A cantilevered flexible plate bends with the stream, and its drag grows as U^(4/3), not U^2:
    Vogel exponent -2/3 at large Cauchy number (Alben, Shelley and Zhang, Nature 420, 479-481, 2002;
    Gosselin, de Langre and Machado-Almeida, J. Fluid Mech. 650, 319-341, 2010, for the normal-velocity
    squared load used here). Over a decade of Cauchy number, 320-3200."""
    plate = FeatherParams(youngs_modulus=1e7, elements=40, damping_time=0.01, **PLATE)  # soft: large Cauchy number
    speeds = np.geomspace(0.1, 0.1 * math.sqrt(10.0), 5)
    ds = simulate(plate, STILL, dataclasses.replace(QUIET, cycles=4), inflows=list(speeds))
    drag = -ds.mean_thrust.values
    cauchy = WATER.density * 2.0 * speeds**2 * plate.length**3 / (2.0 * plate.bending_stiffness / plate.width)
    assert cauchy[0] > 300 and cauchy[-1] / cauchy[0] == pytest.approx(10.0)
    cycles = ds.cycle_mean_thrust.values
    assert np.all(np.abs(cycles[:, -1] / cycles[:, -2] - 1.0) < 2e-3)  # settled
    exponent = np.polyfit(np.log(speeds), np.log(drag), 1)[0]
    assert exponent == pytest.approx(4.0 / 3.0, abs=0.05)
    # and the rigid plate's U^2 is far: the reconfiguration is real
    assert exponent < 1.5


#: Issue 21's independent chain model (written apart from featherstar), p* with constant drag
#: C_n 2, C_t 0, E 1.3 GPa, rate-form added mass, in a stream against the thrust:
#: U [m/s] -> mean thrust [N] at N = 20 elements.
INDEPENDENT_N20 = {0.0: 9.20e-3, 0.01: 4.92e-3, 0.02: 0.78e-3, 0.03: -3.19e-3}


def test_thrust_speed_table_matches_an_independent_chain_model():
    """Within 0.15 mN of the independent model at N = 20 (the two discretisations already differ
    by 0.02 mN at U = 0 and by up to 0.23 mN between their own N = 10 and N = 20), and the speed
    of zero thrust within 1 mm/s of theirs (21.96 mm/s by the same interpolation)."""
    p_star = FeatherParams(width=0.04, length=0.12, youngs_modulus=1.3e9, elements=20)
    stroke = Stroke(rise=0.1, fall=0.5, hold=0.0)
    speeds = sorted(INDEPENDENT_N20)
    curve = thrust_speed_curve(p_star, stroke, SimulationOptions(drag=ConstantDrag(2.0, 0.0)), speeds)
    ours = curve.mean_thrust.values
    theirs = np.array([INDEPENDENT_N20[u] for u in speeds])
    np.testing.assert_allclose(ours, theirs, atol=0.15e-3)
    assert np.all(np.diff(ours) < 0)  # thrust falls with speed
    theirs_zero = zero_thrust_speed(np.array(speeds), theirs)
    assert curve.attrs["zero_thrust_speed_m_s"] == pytest.approx(theirs_zero, abs=1e-3)
    assert bool(curve.periodic.all())


def test_curve_is_continuous_through_zero_and_power_is_reported():
    """Thrust and power are smooth in U through 0 (backwards swimming is allowed): the values at
    -du, 0, +du lie on a line to second order, and efficiency is T U / P (NaN at 0)."""
    f = FeatherParams(width=0.03, length=0.09, elements=6)
    s = Stroke(rise=0.15, fall=0.3, hold=0.05)
    du = 1e-3
    ds = simulate(f, s, SimulationOptions(cycles=4), inflows=[-du, 0.0, du])
    t = ds.mean_thrust.values
    slope = (t[2] - t[0]) / (2 * du)
    assert slope < 0  # a stream against the thrust takes thrust away
    assert abs(t[1] - 0.5 * (t[0] + t[2])) < 1e-3 * abs(t[1])
    p = ds.mean_servo_power.values
    assert np.all(p > 0) and abs(p[1] - 0.5 * (p[0] + p[2])) < 1e-3 * p[1]
    eff = ds.efficiency.values
    assert math.isnan(eff[1]) and eff[2] == pytest.approx(t[2] * du / p[2])
    assert ds.inflow.values.tolist() == [-du, 0.0, du] and ds.inflow.attrs["units"] == "m s-1"


def test_still_water_keeps_its_design_key():
    """Stores of still-water designs stay valid: inflow 0 is not keyed; any other speed is."""
    f, s = FeatherParams(0.04, 0.12), Stroke(0.1, 0.5, 0.0)
    assert design_key(f, s, SimulationOptions()) == design_key(f, s, SimulationOptions(inflow=0.0))
    assert design_key(f, s, SimulationOptions()) != design_key(f, s, SimulationOptions(inflow=0.01))


@pytest.mark.parametrize("bad", [float("nan"), 1.5, -2.0, "fast"])
def test_inflow_out_of_range_is_refused(bad):
    with pytest.raises(ValueError, match="inflow speed"):
        SimulationOptions(inflow=bad)


@pytest.mark.parametrize("text, fragment", [("0:0.03", "START:STOP:COUNT"), ("0:a:3", "numbers"),
                                            ("0.03:0:5", "below STOP"), ("0:0.03:1", "COUNT"),
                                            ("0:inf:4", "finite")])
def test_speed_range_refusals(text, fragment):
    with pytest.raises(ValueError, match=fragment):
        speed_range(text)


def test_feather_thrust_and_curve_commands(tmp_path, capsys):
    design = ["--width-mm", "30", "--length-mm", "90", "--rise", "0.15", "--fall", "0.3", "--hold", "0.05",
              "--elements", "6", "--cycles", "4"]
    assert main(["feather", "thrust", *design, "--inflow-m-s", "0.01", "--json"]) == 0
    thrust = json.loads(capsys.readouterr().out)
    assert thrust["inflow_m_s"] == 0.01 and thrust["mean_power_W"] > 0
    assert thrust["efficiency"] == pytest.approx(thrust["mean_thrust_N"] * 0.01 / thrust["mean_power_W"])
    assert main(["feather", "thrust", *design, "--json"]) == 0
    still = json.loads(capsys.readouterr().out)
    assert still["efficiency"] is None and still["mean_thrust_N"] > thrust["mean_thrust_N"]

    out = tmp_path / "curve"
    assert main(["feather", "curve", *design, "--inflow-m-s=-0.01:0.05:7", "--out", str(out), "--json"]) == 0
    curve = json.loads(capsys.readouterr().out)
    assert len(curve["mean_thrust_N"]) == 7 and curve["inflow_m_s"][1] == pytest.approx(0.0, abs=1e-15)
    assert curve["mean_thrust_N"][2] == pytest.approx(thrust["mean_thrust_N"], rel=1e-9)  # U = 0.01
    assert curve["zero_thrust_speed_m_s"] is None or 0.0 < curve["zero_thrust_speed_m_s"] < 0.05
    assert (out / "curve.nc").stat().st_size > 0 and (out / "curve.png").stat().st_size > 0
    with xr.open_dataset(out / "curve.nc") as ds:
        assert ds.mean_thrust.attrs["units"] == "N" and ds.inflow.attrs["units"] == "m s-1"
        assert "zero_thrust_speed_m_s" in ds.attrs


@pytest.mark.parametrize("flag, fragment", [("2", "inflow_m_s must be"), ("nan", "finite number")])
def test_thrust_refuses_a_bad_inflow_flag(flag, fragment, capsys):
    code = main(["feather", "thrust", "--width-mm", "30", "--length-mm", "90", "--rise", "0.15", "--fall", "0.3",
                 "--hold", "0.05", "--inflow-m-s", flag])
    assert code == 2 and "--inflow-m-s" in (err := capsys.readouterr().err) and fragment in err


def test_sweep_ranks_designs_in_a_stream_and_never_reuses_still_water_rows(tmp_path, capsys):
    """sweep --inflow-m-s (and options.inflow_m_s in a config): every design at that speed; the
    store keeps still-water and stream rows apart (the speed is in the design's key)."""
    config = tmp_path / "small.toml"
    config.write_text("[grid]\nwidth_mm = [20, 40]\nlength_mm = 90\n[options]\ncycles = 3\nelements = 6\n")
    store = str(tmp_path / "store.sqlite")
    runs = {}
    for speed in ("0", "0.01"):
        assert main(["sweep", "--config", str(config), "--out", str(tmp_path / speed), "--store", store,
                     "--no-figures", "--inflow-m-s", speed, "--json"]) == 0
        runs[speed] = json.loads(capsys.readouterr().out)
    assert runs["0.01"]["computed"] == 2 and runs["0.01"]["options"]["inflow_m_s"] == 0.01
    assert runs["0.01"]["best"]["mean_thrust_N"] < runs["0"]["best"]["mean_thrust_N"]
    with xr.open_dataset(tmp_path / "0.01" / "sweep.nc") as ds:
        assert ds.attrs["inflow_m_s"] == 0.01
    config.write_text(config.read_text() + "inflow_m_s = 0.01\n")
    assert main(["sweep", "--config", str(config), "--out", str(tmp_path / "file"), "--store", store,
                 "--no-figures", "--json"]) == 0
    from_file = json.loads(capsys.readouterr().out)
    assert from_file["computed"] == 0 and from_file["best"] == runs["0.01"]["best"]
    config.write_text(config.read_text().replace("inflow_m_s = 0.01", "inflow_m_s = 3"))
    assert main(["sweep", "--config", str(config), "--out", str(tmp_path / "bad"), "--store", store]) == 2
    assert "options.inflow_m_s" in capsys.readouterr().err
