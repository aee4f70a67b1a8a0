"""`reproduce --only X` over a full report merges into it, or is refused without --force (issue 15)."""

from __future__ import annotations

import json
import sys
import types

import pytest

from featherstar.report import run as report_run
from featherstar.report.section import Section


@pytest.fixture
def two_sections(monkeypatch):
    calls = []
    for key in ("alpha", "beta"):
        mod = types.ModuleType(f"fake_report.{key}")

        def reproduce_section(out_dir, quick, key=key):
            calls.append(key)
            (out_dir / f"{key}.png").write_text(key)
            return Section(title=key.title(), markdown=f"{key} text, run {len(calls)}", data={"value": len(calls)})

        mod.reproduce_section = reproduce_section
        monkeypatch.setitem(sys.modules, f"fake_report.{key}", mod)
    monkeypatch.setattr(report_run, "SECTIONS", ["fake_report.alpha", "fake_report.beta"])
    return calls


def test_partial_run_merges_and_keeps_the_other_sections(tmp_path, two_sections):
    report_run.run_report(tmp_path)
    report_run.run_report(tmp_path, only=["beta"])
    numbers = json.loads((tmp_path / "report.json").read_text())
    assert numbers["alpha"]["value"] == 1 and numbers["beta"]["value"] == 3  # alpha kept, beta rerun
    readme = (tmp_path / "README.md").read_text()
    assert "alpha text, run 1" in readme and "beta text, run 3" in readme
    assert readme.index("## Alpha") < readme.index("## Beta")  # report order, not run order


def test_partial_run_over_an_unmergeable_report_needs_force(tmp_path, two_sections):
    (tmp_path / "report.json").write_text(json.dumps({"alpha": {}, "beta": {}}))  # no sections.json
    with pytest.raises(ValueError, match="--force"):
        report_run.run_report(tmp_path, only=["beta"])
    report_run.run_report(tmp_path, only=["beta"], force=True)
    assert set(json.loads((tmp_path / "report.json").read_text())) == {"beta"}


def test_unknown_section_is_refused(tmp_path, two_sections):
    with pytest.raises(ValueError, match="unknown section"):
        report_run.run_report(tmp_path, only=["bogus"])
