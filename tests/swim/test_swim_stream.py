"""The stream feather model: each feather's thrust from the flexible chain in the stream the body's
motion makes, against ``feather thrust --inflow-m-s`` (``simulate(..., inflow=U)``, an independent
path: one design at one speed, no tables, no interpolation) and the thrust-drag balance."""

import json

import numpy as np
import pytest
from scipy.optimize import brentq

from featherstar.cli import main
from featherstar.feather import FeatherParams, SimulationOptions, simulate
from featherstar.robot import Configuration, paper_robot
from featherstar.swim import SwimOptions, kernel, layout, summary, swim
from featherstar.swim.simulate import _setup, _tables
from featherstar.swim.thrust import FEATHER_CYCLES, STREAM_SPEEDS, layer_thrust

ROBOT = paper_robot()
NEUTRAL = (0.0, 0.0, 0.0)
LAYER = ROBOT.layers[0]          # both layers of the paper robot: 120 x 40 mm, controller 1


def _chain_thrust(u: float) -> float:
    """Mean thrust [N] of one of the paper robot's feathers in a stream u [m/s], by ``simulate`` alone."""
    feather = FeatherParams(width=LAYER.feather_width, length=LAYER.feather_length)
    return float(simulate(feather, LAYER.stroke, SimulationOptions(cycles=FEATHER_CYCLES, inflow=u)).mean_thrust)


def _axial_force(config, opts, u: float) -> float:
    """Body-frame force along the thrust axis [N] on ``config`` moving at u [m/s] along it, upright."""
    tables, _ = _tables(config, opts)
    data = _setup(config, np.ones(config.robot.n_layers, dtype=bool), tables, feather_drag_scale=1.0)
    y = np.zeros(layout.N_STATE)
    y[3] = 1.0
    y[9] = u
    F = np.zeros(6)
    kernel.body_force(y, 0.0, data, F)
    return float(F[2])


def test_stream_tables_at_rest_are_the_still_water_tables():
    still = layer_thrust(LAYER, "resolved")
    stream = layer_thrust(LAYER, "resolved", stream=True)
    assert stream.axial.shape == (len(STREAM_SPEEDS), still.axial.shape[1])
    # the stream's batch runs in lock-step lanes, equal to the lone run to round-off (of the peak:
    # the tables are interpolated onto even phases, which mixes neighbouring samples)
    np.testing.assert_allclose(stream.axial[STREAM_SPEEDS.index(0.0)], still.axial[0], rtol=1e-12,
                               atol=1e-12 * np.abs(still.axial).max())
    assert stream.mean == pytest.approx(still.mean, rel=1e-12)
    # the thrust falls with the stream, as a drag-based paddle's does
    means = layer_thrust(LAYER, stream=True).axial[:, 0]
    assert np.all(np.diff(means) < 0)
    assert 0.0 < stream.zero_thrust_speed < STREAM_SPEEDS[-1]


@pytest.mark.validation
@pytest.mark.parametrize("u, rel", [(0.02, 1e-9), (0.015, 5e-3), (-0.035, 5e-3), (0.1, 1e-9)])
def test_towed_body_feels_each_chain_thrust_at_its_speed(u, rel):
    # A body towed at u along its thrust axis: every feather's thrust is the chain's in a stream u.
    # At a table speed it is the same simulation (to rounding); between speeds the linear
    # interpolation errs by less than 0.5 % (issue 21's bound for a towed body).
    c = Configuration.full(ROBOT)
    opts = SwimOptions(feather_drag="stream")
    body = ROBOT.body
    total = _axial_force(c, opts, u)
    # what is not thrust along the axis: the body's damping and the static net weight (upright, +z)
    tables, _ = _tables(c, opts)
    data = _setup(c, np.ones(2, dtype=bool), tables)
    net = (data.body[layout.B_DISPLACED_MASS] - data.body[layout.B_MASS]) * data.body[layout.B_GRAVITY]
    damping = -(body.linear_damping[2] + body.quadratic_damping[2] * abs(u)) * u
    thrust_per_feather = (total - net - damping) / c.n_attached
    assert thrust_per_feather == pytest.approx(_chain_thrust(u), rel=rel, abs=1e-9)


@pytest.mark.validation
@pytest.mark.parametrize("mode, start", [("free", "horizontal"), ("rod", "down")])
def test_terminal_speed_balances_the_chains_thrust_in_the_stream_and_the_body_drag(mode, start):
    # Independent truth: the speed U where 12 T(U) (simulate at that inflow) equals the body's
    # damping c1 U + c2 U^2 (plus, on the rod, the static net weight along it). The feathers'
    # drag along the axis is part of T(U): the chain feels the stream.
    c = Configuration.full(ROBOT)
    ds = swim(c, SwimOptions(duration=40, mode=mode, start=start, buoyancy_centre=NEUTRAL, feather_drag="stream"))
    tables, _ = _tables(c, SwimOptions(feather_drag="stream"))
    data = _setup(c, np.ones(2, dtype=bool), tables)
    weight = (data.body[layout.B_MASS] - data.body[layout.B_DISPLACED_MASS]) * data.body[layout.B_GRAVITY]
    along = weight if mode == "rod" else 0.0           # the rod points the thrust axis down
    c1, c2 = ROBOT.body.linear_damping[2], ROBOT.body.quadratic_damping[2]
    u = brentq(lambda v: 12 * _chain_thrust(v) + along - c1 * v - c2 * v * v, 0.0, 0.05, xtol=1e-7)
    zero = layer_thrust(LAYER, stream=True).zero_thrust_speed
    assert 0.005 < u < zero                               # the stream bounds it below the zero-thrust speed
    assert ds["speed"].values[-1] == pytest.approx(u, rel=0.01)
    if mode == "free":
        p = ds["position"].values
        assert np.abs(p[:, 1:]).max() < 1e-9                 # symmetric: straight along x
        assert ds.attrs["feather_drag"] == "stream"


@pytest.mark.validation
def test_mirror_configurations_swim_mirror_paths_in_the_stream_model():
    # y -> -y maps slot 1 <-> slot 3, 4 <-> 6 (slots at 300, 0, 60, ... deg)
    opts = SwimOptions(duration=10, buoyancy_centre=NEUTRAL, feather_drag="stream")
    a = swim(Configuration.parse(ROBOT, "011111,111111"), opts)
    b = swim(Configuration.parse(ROBOT, "110111,111111"), opts)
    pa, pb = a["position"].values, b["position"].values
    assert np.abs(pa[:, 1]).max() > 1e-3                     # it does turn
    np.testing.assert_allclose(pa[:, 0], pb[:, 0], atol=1e-9)
    np.testing.assert_allclose(pa[:, 1], -pb[:, 1], atol=1e-9)
    np.testing.assert_allclose(pa[:, 2], pb[:, 2], atol=1e-9)


def test_the_stream_slows_the_swim_against_still_water_thrust():
    c = Configuration.full(ROBOT)
    base = dict(duration=20, mode="rod", start="down")
    still = summary(swim(c, SwimOptions(**base)))["mean_downward_speed_m_s"]
    stream = summary(swim(c, SwimOptions(**base, feather_drag="stream")))
    assert stream["mean_downward_speed_m_s"] < 0.8 * still
    assert stream["feather_drag"] == "stream"
    assert all(0.0 < z < 0.05 for z in stream["layer_zero_thrust_speed_m_s"])


def test_pack_refuses_uneven_stream_speeds_and_mismatched_tables():
    c = Configuration.full(ROBOT)
    tables, _ = _tables(c, SwimOptions(feather_drag="stream"))
    bad = dict(tables, inflow=np.array(tables["inflow"]) ** 3)
    with pytest.raises(ValueError, match="evenly spaced"):
        _setup(c, np.ones(2, dtype=bool), bad)
    with pytest.raises(ValueError, match="do not match"):
        _setup(c, np.ones(2, dtype=bool), dict(tables, inflow=np.array([0.0, 0.01])))


def test_stream_model_needs_the_feather_simulators_thrust():
    with pytest.raises(ValueError, match="stream feather model"):
        swim(Configuration.full(ROBOT), SwimOptions(duration=1, thrust_source="robot", feather_drag="stream"))


def test_swim_cli_takes_the_stream_model(capsys):
    assert main(["swim", "--duration", "2", "--feather-drag", "stream", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["feather_drag"] == "stream"
    assert len(out["layer_zero_thrust_speed_m_s"]) == 2


def test_swim_cli_refuses_the_stream_model_on_the_robot_files_thrust(capsys):
    assert main(["swim", "--duration", "2", "--feather-drag", "stream", "--thrust-source", "robot"]) == 2
    assert "stream feather model" in capsys.readouterr().err
