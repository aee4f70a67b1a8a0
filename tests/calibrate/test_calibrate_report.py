"""The report's calibration section (quick mode): the rig twin's hidden E recovered from its
files, the findings table over E, the Fig. 5-style bars; a rerun's findings come from the store."""

from __future__ import annotations

import json

import pytest

from featherstar.report.calibrate import RECOVERY_TOL, TRUTH, reproduce_section
from featherstar.report.run import SECTIONS


def _small_plan(original, quick: bool):
    """The quick plan cut for the default test run (~100 s -> ~25 s on the loaded CI machine): one
    geometry (40 x 140 mm, the most E-sensitive of the two: dT/dE ~13 mN/GPa) x the two strokes, and
    the findings at two points on the E axis (the defaults' 1.3 GPa and the truth's 1.9). E's std from
    2 designs is ~1.5 % (twin files over seeds), so the 5 % bound sits at > 3 of its sigmas."""
    plan = original(True)
    plan["geometries"] = [(40.0, 140.0)]
    plan["grid"] = dict(plan["grid"], modulus_gpa=(1.3, 1.9))
    return plan


def test_calibrate_section_small(tmp_path, monkeypatch):
    from featherstar.report import calibrate

    original = calibrate._plan
    monkeypatch.setattr(calibrate, "_plan", lambda quick, full_findings=False: _small_plan(original, quick))
    _check_section(tmp_path, points=2, designs=2)


def test_calibrate_section_gives_the_same_numbers_twice(tmp_path, monkeypatch):
    # The twin runs on its virtual clock: its samples, its noise and so every fitted number are the
    # same on every run, whatever the machine's load (issue 19: the wall clock moved drag_scale by 5 %).
    from featherstar.report import calibrate

    original = calibrate._plan
    monkeypatch.setattr(calibrate, "_plan", lambda quick, full_findings=False: _small_plan(original, quick))
    first = reproduce_section(tmp_path / "a", quick=True).data
    second = reproduce_section(tmp_path / "b", quick=True).data
    assert json.dumps(first, sort_keys=True) == json.dumps(second, sort_keys=True)
    assert first["identification"]["fitted"]["modulus_gpa"] is not None


@pytest.mark.slow
def test_calibrate_section_quick(tmp_path):
    _check_section(tmp_path, points=4, designs=4)


def _check_section(tmp_path, points: int, designs: int):
    assert "featherstar.report.calibrate" in SECTIONS
    section = reproduce_section(tmp_path, quick=True)
    assert section.data["identification"]["designs"] == designs
    ident = section.data["identification"]
    # the twin's truth, which the fit did not see, recovered from the noisy designs
    err = ident["relative_error"]["modulus_gpa"]
    assert abs(err) <= RECOVERY_TOL["quick"], ident["fitted"]
    assert ident["within_tolerance"] and ident["known"] == {"drag_scale": TRUTH["drag_scale"]}
    # the fitted model brings the simulation to the twin: every design within 3 of its standard
    # errors (a median ratio within 5 % held only by luck: the slow stroke's mean has a 6 % error)
    for d in ident["designs_table"]:
        assert abs(d["fitted_N"] - d["measured_N"]) <= 3 * d["sigma_N"], d
    assert (tmp_path / "calibrate_twin_bars.png").stat().st_size > 0
    from featherstar.model import load_model

    written = load_model(tmp_path / "calibrate_twin_model.toml")
    assert written.value("modulus_gpa") == ident["fitted"]["modulus_gpa"]
    assert written.value("drag_scale") == TRUTH["drag_scale"]
    table = {r["id"]: r for r in section.data["findings"]["table"]}
    assert len(table) == 6
    # the rod findings swum at the grid's points (all on the E axis through the defaults)
    assert table["optimised_beats_baseline"]["evaluated_at_points"] == points
    assert section.data["findings"]["rod"]["points"] == points
    assert table["controller_1_best_2_second"]["holds_with_defaults"] is True
    assert section.data["findings"]["points"] == points
    assert "| finding | source | holds with defaults? | holds with the best parameters? |" in section.markdown
    json.dumps(section.data)


def test_findings_rerun_simulates_nothing(tmp_path, monkeypatch):
    from featherstar.calibrate.findings import search as findings_search
    from featherstar.report import calibrate

    plan = calibrate._plan(True)
    plan["grid"] = {"modulus_gpa": (1.3,), "drag_scale": (1.0,), "added_mass_coefficient": (1.0,),
                    "damping_time_s": (0.0,)}
    plan["findings_cycles"] = 1
    first = calibrate.findings(tmp_path, plan)
    assert first["simulated"] == 29 and first["reused"] == 0
    assert first["rod"]["swum"] == 4 and first["rod"]["reused"] == 0
    monkeypatch.setattr(findings_search, "simulate_chunk", lambda tasks, options: 1 / 0)
    monkeypatch.setattr(findings_search, "rod_speed", lambda *a, **k: 1 / 0)   # neither thrust nor rod runs
    again = calibrate.findings(tmp_path, plan)
    assert again["simulated"] == 0 and again["findings"] == first["findings"]
    assert again["rod"]["swum"] == 0 and again["rod"]["reused"] == 4
