"""``featherstar reproduce --model-file FILE``: the sections simulate on the file's model, the report
names it (path and SHA-256) at its top and in report.json, a kept section of another model is not
merged, and a bad file is refused (exit 2) before any section runs."""

from __future__ import annotations

import json
import sys
import types

import pytest

from featherstar.cli import main
from featherstar.feather import FeatherParams, SimulationOptions, simulate
from featherstar.model.modelfile import model_from_dict, save_model
from featherstar.model.provenance import sha256_file
from featherstar.report import run as report_run
from featherstar.report.section import Section
from featherstar.stroke import Stroke


@pytest.fixture()
def stiff(tmp_path):
    return save_model(model_from_dict({"feather": {"modulus_gpa": 2.0}}, None), tmp_path / "stiff.toml")


def test_reproduce_feather_runs_on_the_model_file(tmp_path, stiff):
    plain, with_model = tmp_path / "plain", tmp_path / "model"
    assert main(["-q", "reproduce", "--quick", "--only", "feather", "--out", str(plain)]) == 0
    assert main(["-q", "reproduce", "--quick", "--only", "feather", "--out", str(with_model),
                 "--model-file", str(stiff)]) == 0
    a = json.loads((plain / "report.json").read_text())["feather"]
    b = json.loads((with_model / "report.json").read_text())["feather"]
    assert a["model_file"] is None
    assert b["model_file"] == {"path": str(stiff), "sha256": sha256_file(stiff)}
    # E 1.3 -> 2 GPa moves p*'s thrust by tens of per cent (docs/feather.md: 10.7 vs 6.1 mN at 10 cycles)
    assert abs(b["p_star_mean_thrust_N"] / a["p_star_mean_thrust_N"] - 1) > 0.1
    # and it is the model's thrust: a direct simulate call at E = 2 GPa, 4 cycles (the quick run's)
    direct = simulate(FeatherParams(0.040, 0.120, youngs_modulus=2.0e9), Stroke.from_deg(0.1, 0.5, 0.0),
                      SimulationOptions(cycles=4))
    assert b["p_star_mean_thrust_N"] == pytest.approx(float(direct.mean_thrust), rel=1e-12)
    readme = (with_model / "README.md").read_text()
    assert sha256_file(stiff) in readme.split("##")[0]   # named at the top, before the first section
    assert "E = 2 GPa" in readme and "E = 1.3 GPa" in (plain / "README.md").read_text()


def test_bad_model_file_is_refused_before_any_work(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[feather]\nmodulus_gpa = -1\n")
    out = tmp_path / "report"
    assert main(["reproduce", "--quick", "--only", "feather", "--out", str(out), "--model-file", str(bad)]) == 2
    assert "modulus_gpa" in capsys.readouterr().err
    assert not (out / "README.md").exists() and not (out / "feather").exists()
    assert main(["reproduce", "--quick", "--out", str(out), "--model-file", str(tmp_path / "missing.toml")]) == 2


@pytest.fixture()
def two_sections(monkeypatch):
    """Two fake sections that take the model and write its E into their numbers."""
    for key in ("alpha", "beta"):
        mod = types.ModuleType(f"fake_model_report.{key}")

        def reproduce_section(out_dir, quick, model=None, key=key):
            e = model.value("modulus_gpa") if model is not None else None
            return Section(title=key.title(), markdown=f"{key} with E {e}", data={"modulus_gpa": e})

        mod.reproduce_section = reproduce_section
        monkeypatch.setitem(sys.modules, f"fake_model_report.{key}", mod)
    monkeypatch.setattr(report_run, "SECTIONS", ["fake_model_report.alpha", "fake_model_report.beta"])


def test_a_partial_run_keeps_only_sections_of_the_same_model(tmp_path, stiff, two_sections):
    from featherstar.model.modelfile import load_model

    other = save_model(model_from_dict({"feather": {"modulus_gpa": 1.6}}, None), tmp_path / "other.toml")
    out = tmp_path / "r"
    report_run.run_report(out, model=load_model(stiff))
    report_run.run_report(out, only=["beta"], model=load_model(stiff))       # same model: alpha kept
    numbers = json.loads((out / "report.json").read_text())
    assert set(numbers) == {"alpha", "beta"} and numbers["alpha"]["modulus_gpa"] == 2.0
    report_run.run_report(out, only=["beta"], model=load_model(other))       # another model: alpha dropped
    numbers = json.loads((out / "report.json").read_text())
    assert set(numbers) == {"beta"} and numbers["beta"]["modulus_gpa"] == 1.6
    assert numbers["beta"]["model_file"]["sha256"] == sha256_file(other)
    assert "alpha" not in (out / "README.md").read_text().lower()
    report_run.run_report(out, only=["alpha"])                               # the defaults: beta dropped
    assert set(json.loads((out / "report.json").read_text())) == {"alpha"}
