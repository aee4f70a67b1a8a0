"""The findings search with a known truth: the simulator replaced by a hand-built thrust law in
which we know, point by point, which findings hold; the report's counts, sets, best point and
verdict are checked against that, and a rerun on the same store simulates nothing.

The law (thrust [N] of width w, length l, controller c at E, drag scale d, added mass a, damping z):
controller 1 10 mN, 2 8 mN (11 mN when z > 0: order broken), 3 2 mN when d >= 1.4, else 6 mN
(poor iff d = 1.4); times a geometry factor: 40 x 120 1.2 when E <= 1.3 (else 1.0), 25 x 140
1.1, 50 x 140 1.3 except at E 0.8 with d 0.7 (then 1.0), the rest 1. So on GRID (72 points):
p* best iff E <= 1.3 (36), order iff z = 0 (36), controller 3 poor iff d = 1.4 (24), the good
region iff E = 0.8 and d = 0.7 (6). The good region never holds with controller 3 poor; p*, order
and controller 3 poor hold together at E <= 1.3, d = 1.4, z = 0 (6 points), nearest the defaults
at E 1.3, d 1.4, a 1.

The rod speeds (``rod_speed`` replaced too) [m/s]: optimised 120 x 40 mm 16 mm/s with controller 1,
14.4 with 2 (16 when d = 0.7); baseline 192 x 25 mm 9 and 8 when E <= 1.3, else 11 and 10. So
optimised > 1.6 x baseline iff E <= 1.3 (36 points), controller 2 5-15 % slower iff d != 0.7 (48).
With them the best point is still E 1.3, d 1.4 (5 of 6), and the five hold together at 6 points.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from featherstar.calibrate.findings import search as findings_search
from featherstar.calibrate.findings.table import load_findings
from featherstar.calibrate.findings.report import summarize
from featherstar.feather import MODEL_VERSION
from featherstar.stroke import Stroke
from featherstar.sweep.store import SCALARS

FINDINGS = load_findings()


def _thrust(p: dict) -> float:
    w, l, c = p["width_mm"], p["length_mm"], p["controller"]
    base = {1: 10e-3, 2: 11e-3 if p["damping_time_s"] > 0 else 8e-3,
            3: 2e-3 if p["drag_scale"] >= 1.4 else 6e-3}[c]
    if (w, l) == (40.0, 120.0):
        g = 1.2 if p["modulus_gpa"] <= 1.3 else 1.0
    elif (w, l) == (25.0, 140.0):
        g = 1.1
    elif (w, l) == (50.0, 140.0):
        g = 1.0 if (p["modulus_gpa"], p["drag_scale"]) == (0.8, 0.7) else 1.3
    else:
        g = 1.0
    return g * base


def _rod(w, l, stroke, model, duration):
    e, d = model.value("modulus_gpa"), model.value("drag_scale")
    c = 1 if stroke.hold == 0.0 else 2
    if (w, l) == (40.0, 120.0):
        v = 16e-3 if c == 1 or d == 0.7 else 14.4e-3
    else:
        v = (9e-3 if c == 1 else 8e-3) + (0.0 if e <= 1.3 else 2e-3)
    return v, True


class FakeRod:
    """Stands in for findings_search.rod_speed (the rod swim): the law above; counts runs."""

    def __init__(self):
        self.runs = 0

    def __call__(self, w, l, stroke, model=None, duration=findings_search.ROD_DURATION_S):
        self.runs += 1
        return _rod(w, l, stroke, model, duration)


class FakeSimulator:
    """Stands in for sweep.execute.simulate_chunk: store rows with the law's thrust; counts designs."""

    def __init__(self):
        self.designs = 0

    def __call__(self, tasks, options):
        self.designs += len(tasks)
        rows = []
        for t in tasks:
            # the task's simulator inputs carry the grid values (checked against its params)
            assert t.feather.youngs_modulus == pytest.approx(t.params["modulus_gpa"] * 1e9)
            assert t.feather.drag_scale == t.params["drag_scale"]
            v = _thrust(t.params)
            rows.append({"key": t.key, "model_version": MODEL_VERSION, "params": t.params, "status": "ok",
                         **{c: 0.0 for c in SCALARS}, "mean_thrust": v, "periodic": True,
                         "cycle_mean_thrust": np.full(options.cycles, v)})
        return rows


@pytest.fixture
def fake(monkeypatch):
    sim = FakeSimulator()
    monkeypatch.setattr(findings_search, "simulate_chunk", sim)
    sim.rod = FakeRod()
    monkeypatch.setattr(findings_search, "rod_speed", sim.rod)
    # three distinct strokes without computing controller 3 (it runs the feather simulator)
    monkeypatch.setattr(findings_search, "controllers",
                        lambda: {1: Stroke(0.1, 0.5, 0.0), 2: Stroke(0.1, 1.0, 1.0), 3: Stroke(0.3, 0.3, 0.0)})
    return sim


def _by_id(summary):
    return {f["id"]: f for f in summary["findings"]}


def test_report_matches_the_known_truth(fake, tmp_path):
    result = findings_search.search(FINDINGS, cycles=2, store=tmp_path / "s.sqlite")
    s = summarize(FINDINGS, result)
    f = _by_id(s)
    assert s["points"] == 72  # the defaults are a grid point: not added again
    assert {k: f[k]["holds_at_points"] for k in f} == {
        "p_star_best_geometry": 36, "controller_1_best_2_second": 36, "controller_3_poor": 24,
        "good_region": 6, "optimised_beats_baseline": 36, "controller_2_ten_percent_slower": 48}
    assert f["optimised_beats_baseline"]["values_where_holds"]["modulus_gpa"] == [0.8, 1.3]
    assert f["controller_2_ten_percent_slower"]["values_where_holds"]["drag_scale"] == [1.0, 1.4]
    assert f["p_star_best_geometry"]["values_where_holds"]["modulus_gpa"] == [0.8, 1.3]
    assert f["good_region"]["values_where_holds"]["drag_scale"] == [0.7]
    # defaults E 1.3, d 1, a 1, z 0: p* and the order hold, controller 3 (6 of 10 mN) and the region do not
    assert {k: f[k]["holds_with_defaults"] for k in f} == {
        "p_star_best_geometry": True, "controller_1_best_2_second": True, "controller_3_poor": False,
        "good_region": False, "optimised_beats_baseline": True, "controller_2_ten_percent_slower": True}
    assert f["good_region"]["seen_at_defaults"] == "best 50 x 140 mm"
    assert f["controller_3_poor"]["seen_at_defaults"] == "controller 3 at most 0.60 of the best"
    assert f["optimised_beats_baseline"]["evaluated"] and f["optimised_beats_baseline"]["evaluated_at_points"] == 72
    # at the defaults: 16 / 9 and 14.4 / 8, controller 2 / 1 = 0.9
    assert f["optimised_beats_baseline"]["seen_at_defaults"] == "ratios 1.78, 1.80"
    assert f["controller_2_ten_percent_slower"]["seen_at_defaults"] == "ratios 0.90"
    assert s["best"]["params"] == {"modulus_gpa": 1.3, "drag_scale": 1.4, "added_mass_coefficient": 1.0,
                                   "damping_time_s": 0.0}
    assert s["best"]["holds"] == ["controller_1_best_2_second", "controller_2_ten_percent_slower",
                                  "controller_3_poor", "optimised_beats_baseline", "p_star_best_geometry"]
    assert s["best"]["fails"] == ["good_region"] and (s["best"]["count"], s["best"]["of"]) == (5, 6)
    together = {tuple(t["findings"]): t["points"] for t in s["together"]}
    assert together[("controller_1_best_2_second", "controller_2_ten_percent_slower", "controller_3_poor",
                     "optimised_beats_baseline", "p_star_best_geometry")] == 6
    assert together[("controller_1_best_2_second", "good_region", "optimised_beats_baseline",
                     "p_star_best_geometry")] == 3
    assert not any({"good_region", "controller_3_poor"} <= set(t) for t in together)
    assert s["all_hold_together"] is False
    assert any(v.startswith("no point satisfies all 6") for v in s["verdict"])
    assert s["simulated"] == 72 * 29 and s["reused"] == 0
    assert s["rod"] | {"not_settled": []} == {"mode": "all", "points": 72, "duration_s": findings_search.ROD_DURATION_S,
                                               "swum": 72 * 4, "reused": 0, "not_settled": []}
    assert fake.rod.runs == 72 * 4
    json.dumps(s)  # JSON-able


def test_rerun_on_the_store_simulates_nothing(fake, tmp_path):
    store = tmp_path / "s.sqlite"
    first = summarize(FINDINGS, findings_search.search(FINDINGS, findings_search.QUICK_GRID, 2, store=store))
    n = fake.designs
    again = findings_search.search(FINDINGS, findings_search.QUICK_GRID, 2, store=store)
    assert fake.designs == n and again.simulated == 0 and again.reused == n
    runs = fake.rod.runs        # the rod speeds too: from the store's table, none swum again
    assert runs == 12 * 4 and again.rod_swum == 0 and again.rod_reused == 12 * 4
    assert summarize(FINDINGS, again)["findings"] == first["findings"]


def test_a_finding_that_holds_nowhere_is_said_so(fake):
    # a grid without d = 1.4 (controller 3 never poor) and without the defaults' E: defaults added
    grid = {"modulus_gpa": (1.9, 3.0), "drag_scale": (0.7, 1.0), "added_mass_coefficient": (1.0,),
            "damping_time_s": (0.0,)}
    s = summarize(FINDINGS, findings_search.search(FINDINGS, grid, 2))
    assert s["points"] == 5 and s["defaults"]["modulus_gpa"] == 1.3
    assert _by_id(s)["controller_3_poor"]["holds_at_points"] == 0
    assert any(v.startswith("controller_3_poor: holds at none of the 5 points evaluated; seen instead: "
                            "controller 3 at most 0.60 of the best at 5") for v in s["verdict"])


@pytest.mark.parametrize("grid, needle", [
    ({"modulus": (1.0,)}, "unknown parameter 'modulus'"),
    ({"modulus_gpa": (1300.0,)}, "modulus_gpa = 1300.0 is outside"),
    ({"drag_scale": ()}, "drag_scale has no values"),
])
def test_bad_grid_refused(grid, needle):
    with pytest.raises(ValueError, match=needle):
        findings_search.search(FINDINGS, grid, 2)


def test_command_json_and_outputs(fake, tmp_path, capsys):
    from featherstar import cli

    out = tmp_path / "f"
    assert cli.main(["calibrate", "findings", "--quick", "--out", str(out), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["points"] == 12 and s["cycles"] == 4 and (out / "findings_store.sqlite").exists()
    assert json.loads((out / "findings.json").read_text()) == s
    assert cli.main(["calibrate", "findings", "--quick", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "0 designs simulated, 348 from the store" in text and "not evaluated" not in text  # rod findings too


def test_quick_rod_mode_evaluates_the_axes_through_the_defaults(fake):
    s = summarize(FINDINGS, findings_search.search(FINDINGS, cycles=2, rod="axes"))
    f = _by_id(s)
    # the defaults and each parameter alone off them: 1 + 3 (E) + 2 (drag) + 2 (added mass) + 1 (damping)
    assert s["rod"]["points"] == 9 and fake.rod.runs == 9 * 4
    assert f["optimised_beats_baseline"]["evaluated_at_points"] == 9
    # E <= 1.3 on the axes: the defaults, E 0.8 and the four other one-off points
    assert f["optimised_beats_baseline"]["holds_at_points"] == 7
    assert f["p_star_best_geometry"]["evaluated_at_points"] == 72   # the thrust findings everywhere


def test_rod_none_leaves_the_rod_findings_not_evaluated(fake):
    s = summarize(FINDINGS, findings_search.search(FINDINGS, findings_search.QUICK_GRID, 2, rod="none"))
    assert not _by_id(s)["optimised_beats_baseline"]["evaluated"] and fake.rod.runs == 0
    assert any("optimised_beats_baseline: not evaluated" in v and "rod mode 'none'" in v for v in s["verdict"])
    with pytest.raises(ValueError, match="rod findings mode"):
        findings_search.search(FINDINGS, findings_search.QUICK_GRID, 2, rod="some")


def test_rod_duration_reaches_the_steady_speed():
    # ROD_DURATION_S against a run twice as long at the grid's slowest-settling corner (measured: E 0.8,
    # drag 0.7, added mass 0.5 settles last, 12 s to 1 %): the same steady speed within ROD_SETTLED
    model = findings_search.point_model({"modulus_gpa": 0.8, "drag_scale": 0.7, "added_mass_coefficient": 0.5})
    stroke = Stroke(0.1, 0.5, 0.0)
    v, settled = findings_search.rod_speed(40.0, 120.0, stroke, model)
    v_long, _ = findings_search.rod_speed(40.0, 120.0, stroke, model, duration=2 * findings_search.ROD_DURATION_S)
    assert settled and v > 0
    assert v == pytest.approx(v_long, rel=findings_search.ROD_SETTLED)
