"""Bad data files and model files are refused naming the value, exit 2, nothing written."""

from __future__ import annotations

import pytest

from featherstar.cli import main
from featherstar.model.modelfile import model_from_dict

HEADER = "width_mm,length_mm,rise_s,fall_s,hold_s,thrust_N,thrust_std_N,repeats"
GOOD = "40,120,0.1,0.5,0,0.0107,0.0005,5"


@pytest.mark.parametrize("text, needle", [
    ("width_mm,length_mm,rise_s,fall_s,hold_s,thrust_N,repeats\n40,120,0.1,0.5,0,0.01,5",
     "missing columns thrust_std_N"),
    (f"{HEADER}\n40,120,0.1,0.5,0,nan,0.0005,5", "thrust_N must be finite"),
    (f"{HEADER}\n40,120,0.1,0.5,0,0.01,0.0005,-3", "repeats must be a whole number >= 1, got '-3'"),
    (f"{HEADER}\n40,120,0.1,0.5,0,10.7,0.0005,5", "above 10 N"),
    (f"{HEADER}\n400,120,0.1,0.5,0,0.01,0.0005,5", "width_mm = 400.0 is outside the model's validity"),
    (f"{HEADER}\n40,120,0.1,0.5,0,0.01,0,5", "thrust_std_N must be > 0"),
])
def test_bad_data_refused_before_anything(tmp_path, capsys, text, needle):
    data = tmp_path / "bad.csv"
    data.write_text(text + "\n")
    out = tmp_path / "out"
    assert main(["calibrate", "feather", "--data", str(data), "--fit", "modulus", "--out", str(out)]) == 2
    assert needle in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("doc, needle", [
    ({"feather": {"modulus": 1.9}}, "unknown [feather] key 'modulus'"),
    ({"feather": {"modulus_gpa": 1.9e9}}, "feather.modulus_gpa must be in [0.01, 100], got 1900000000.0"),
    ({"feather": {"drag_scale": -1.0}}, "feather.drag_scale must be in [0, 10], got -1.0"),
    ({"feather": {"added_mass_coefficient": {"value": 1.0, "source": "guess"}}}, "source must be one of"),
    ({"body": {"linear_damping": [0.1, 0.1]}}, "body.linear_damping must be 6 numbers"),
    ({"drag": {"model": "cfd"}}, "drag.model must be one of"),
    ({"extra": {}}, "unknown tables or keys ['extra']"),
])
def test_bad_model_file_refused(tmp_path, capsys, doc, needle):
    with pytest.raises(ValueError) as exc:
        model_from_dict(doc, "m.toml")
    assert needle in str(exc.value)
    # and through the CLI, before any simulation, exit 2
    import tomli_w

    mf = tmp_path / "m.toml"
    mf.write_text(tomli_w.dumps(doc))
    data = tmp_path / "d.csv"
    data.write_text(f"{HEADER}\n{GOOD}\n")
    out = tmp_path / "out"
    assert main(["compare", "thrust", "--data", str(data), "--model-file", str(mf), "--out", str(out)]) == 2
    assert needle.split(" must")[0].split(" '")[0] in capsys.readouterr().err
    assert not out.exists()


def test_unknown_fit_parameter(tmp_path, capsys):
    data = tmp_path / "d.csv"
    data.write_text(f"{HEADER}\n{GOOD}\n")
    assert main(["calibrate", "feather", "--data", str(data), "--fit", "modulus,viscosity", "--out",
                 str(tmp_path / "o")]) == 2
    assert "unknown parameter 'viscosity'" in capsys.readouterr().err


def test_model_file_round_trip_and_defaults_change_nothing(tmp_path):
    from featherstar.feather import FeatherParams, simulate
    from featherstar.model import load_model, save_model
    from featherstar.stroke import Stroke

    m = model_from_dict({"feather": {"modulus_gpa": {"value": 1.9, "source": "fitted", "std": 0.02},
                                     "drag_scale": 1.3}, "drag": {"model": "constant", "cn": 2.0, "ct": 0.05},
                         "body": {"linear_damping": [0.1, 0.1, 0.2, 0.0, 0.0, 0.0]}}, None)
    path = save_model(m, tmp_path / "m.toml")
    back = load_model(path)
    assert back.feather == m.feather and back.body == m.body and back.drag == m.drag
    # multipliers at their default 1 change no number (issue 9)
    f = FeatherParams(0.04, 0.12)
    s = Stroke(0.1, 0.5, 0.0)
    a = simulate(f, s, cycles=2)
    b = simulate(FeatherParams(0.04, 0.12, added_mass_coefficient=1.0, drag_scale=1.0), s, cycles=2)
    assert float(a.mean_thrust) == float(b.mean_thrust)
    c = simulate(FeatherParams(0.04, 0.12, drag_scale=1.3), s, cycles=2)
    assert float(c.mean_thrust) != float(a.mean_thrust)


@pytest.mark.parametrize("name, content, named", [
    ("a.nc", b"\x89HDF\r\n\x1a\n" + b"\x00" * 40, "is not a netCDF file"),          # a truncated netCDF-4
    ("b.nc", b"thrust_N,width_mm\n1,2\n", "is not a netCDF file"),                    # a CSV named .nc
    ("c.nc", b"\x89PNG\r\n\x1a\n" + b"\x00" * 40, "is not a netCDF file"),            # a PNG named .nc
    ("d.csv", b"\xff\xfe\x00\x81binary", "is not a text file (expected CSV in UTF-8)"),
    ("e.csv", b"width_mm,length_mm,width_mm,rise_s\n40,120,40,0.1\n", "names column 'width_mm' more than once"),
])
def test_unreadable_data_files_are_named_without_a_traceback(tmp_path, capsys, name, content, named):
    from featherstar.cli import main

    f = tmp_path / name
    f.write_bytes(content)
    out = tmp_path / "cmp"
    assert main(["compare", "thrust", "--data", str(f), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert named in err and str(f) in err and "Traceback" not in err
    assert not out.exists()


def test_a_binary_model_file_is_named(tmp_path, capsys):
    from featherstar.cli import main

    f = tmp_path / "m.toml"
    f.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00")
    assert main(["swim", "--duration", "1", "--model-file", str(f)]) == 2
    assert "is not a text file (expected TOML in UTF-8)" in capsys.readouterr().err


@pytest.mark.parametrize("posterior, named", [
    ('names = ["modulus_gpa"]\nsamples = [[1.9e9], [2.0e9]]', "posterior row 1: modulus_gpa must be in [0.01, 100]"),
    ('names = ["modulus_gpa", "drag_scale"]\nsamples = [[1.9, 1.3], [2.0]]', "each the same length"),
])
def test_posterior_samples_in_the_wrong_unit_or_ragged_are_refused(tmp_path, capsys, posterior, named):
    from featherstar.cli import main

    f = tmp_path / "m.toml"
    f.write_text(f"[feather]\nmodulus_gpa = 1.9\n[posterior]\n{posterior}\n")
    assert main(["swim", "--duration", "1", "--model-file", str(f)]) == 2
    err = capsys.readouterr().err
    assert named in err and "Traceback" not in err
