"""``--model-file`` on swim, plan and rig measure, and the ``model=`` option of ``sim://``: the
file's feather values reach the simulator (checked against a direct simulate call, a separate
path), bad files are refused naming the option, exit 2, before any work."""

from __future__ import annotations

import json

import pytest

from featherstar.cli import main
from featherstar.feather import FeatherParams, SimulationOptions, simulate
from featherstar.model.modelfile import load_model, model_from_dict, save_model
from featherstar.robot.description import load_robot
from featherstar.swim.thrust import FEATHER_CYCLES, layer_thrust

#: The model the commands are given (a stiffer, draggier feather than the defaults).
DOC = {"feather": {"modulus_gpa": 2.5, "drag_scale": 1.3},
       "body": {"linear_damping": [0.2, 0.2, 0.2, 0.0, 0.0, 0.0]}}


@pytest.fixture()
def model_file(tmp_path):
    return save_model(model_from_dict(DOC, None), tmp_path / "model.toml")


def test_swim_thrust_uses_the_model(model_file):
    layer = load_robot("paper").layers[0]
    model = load_model(model_file)
    got = layer_thrust(layer, model=model).mean
    ds = simulate(FeatherParams(width=layer.feather_width, length=layer.feather_length, youngs_modulus=2.5e9,
                                drag_scale=1.3), layer.stroke, SimulationOptions(cycles=FEATHER_CYCLES))
    # the same simulation by two paths: equal to rounding
    assert got == pytest.approx(float(ds.mean_thrust), rel=1e-12)
    assert got != pytest.approx(layer_thrust(layer).mean, rel=1e-3)  # and the model changed it


def test_swim_cli_model_file(model_file, capsys):
    assert main(["swim", "--duration", "1", "--json"]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert main(["swim", "--duration", "1", "--json", "--model-file", str(model_file)]) == 0
    res = json.loads(capsys.readouterr().out)
    assert plain["model_file"] is None
    assert res["model_file"]["path"] == str(model_file) and len(res["model_file"]["sha256"]) == 64
    assert res["mean_speed_m_s"] != pytest.approx(plain["mean_speed_m_s"], rel=1e-4)


def test_plan_refuses_a_bad_model_file(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('[feather]\nmodulus_gpa = 1.9e9\n')
    assert main(["plan", "--heading", "10", "--model-file", str(bad)]) == 2
    assert "feather.modulus_gpa must be in [0.01, 100], got 1900000000.0" in capsys.readouterr().err


def test_sim_url_model_option(model_file, tmp_path):
    from featherstar.device import Device

    with Device(f"sim://?rig=1&eeprom=off&model={model_file}") as dev:
        assert dev._port.board.thrust.model == load_model(model_file)
    with Device("sim://?rig=1&eeprom=off") as dev:
        assert dev._port.board.thrust.model is None


@pytest.mark.parametrize("option, needle", [
    ("model=", "sim:// option model must be a file path, got ''"),
    ("model={missing}", "sim:// option model: "),
    ("model={bad}", "feather.drag_scale must be in [0, 10], got -1.0"),
])
def test_sim_url_bad_model_refused_at_open(tmp_path, option, needle):
    from featherstar.device import Device

    bad = tmp_path / "bad.toml"
    bad.write_text('[feather]\ndrag_scale = -1.0\n')
    url = "sim://?rig=1&eeprom=off&" + option.format(missing=tmp_path / "none.toml", bad=bad)
    with pytest.raises(ValueError) as exc:
        Device(url).open()
    assert needle in str(exc.value)


@pytest.mark.parametrize("port, needle", [
    ("/dev/ttyACM0", "--model-file sets the feather of the twin (a sim:// port)"),
    ("sim://?rig=1&model=x.toml", "--model-file and the port's model= option both name a model"),
])
def test_rig_measure_model_file_needs_the_twin(model_file, tmp_path, capsys, port, needle):
    out = tmp_path / "out"
    assert main(["rig", "measure", "--port", port, "--rise", "0.1", "--fall", "0.5", "--hold", "0",
                 "--model-file", str(model_file), "--out", str(out)]) == 2
    assert needle in capsys.readouterr().err
    assert not out.exists()


def test_sim_port_with_model_keeps_the_other_options():
    from featherstar.model.arguments import sim_port_with_model

    url = sim_port_with_model("sim://?rig=1&seed=3", "/tmp/a b.toml")
    from featherstar.device.twin.options import parse_url

    opts = parse_url(url)
    assert (opts.rig, opts.seed, opts.model) == (True, 3, "/tmp/a b.toml")
    assert url.startswith("sim://?")                    # the "//" kept: the URL handler opens it
    assert sim_port_with_model("sim://", None) == "sim://"


def test_rig_measure_runs_the_twin_on_a_model_file(model_file, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["rig", "measure", "--port", "sim://?rig=1&clock=virtual&eeprom=off", "--rise", "0.1", "--fall",
                 "0.5", "--hold", "0", "--cycles", "2", "--repeats", "1", "--settle-cycles", "1",
                 "--model-file", str(model_file), "--out", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["model_file"]
