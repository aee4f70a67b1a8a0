"""Each finding's predicate on hand-built results: true where the finding holds, false where a
hand-made change breaks it, None where a design it needs is missing."""

from __future__ import annotations

import pytest

from featherstar.calibrate.findings.table import load_findings

FINDINGS = {f.id: f for f in load_findings()}
FIVE = [(25.0, 120.0), (25.0, 140.0), (32.5, 130.0), (40.0, 120.0), (40.0, 140.0)]


def _thrust(per_geometry=None, per_controller=(10e-3, 8e-3, 2e-3)):
    """thrust [N]: controller c's value x a geometry factor (p* 1.2, the rest 1)."""
    out = {}
    for w, l in FINDINGS["good_region"].params["designs"] + FIVE:
        g = (per_geometry or {}).get((w, l), 1.2 if (w, l) == (40.0, 120.0) else 1.0)
        for c, t in enumerate(per_controller, start=1):
            out[(w, l, c)] = g * t
    return {"thrust": out}


def _speed(opt=(16e-3, 14.4e-3), base=(9e-3, 8e-3)):
    return {"rod_speed": {(40.0, 120.0, 1): opt[0], (40.0, 120.0, 2): opt[1],
                          (25.0, 192.0, 1): base[0], (25.0, 192.0, 2): base[1]}}


def test_the_shipped_file_lists_the_six_findings_with_sources():
    assert set(FINDINGS) == {"p_star_best_geometry", "controller_1_best_2_second", "controller_3_poor",
                             "good_region", "optimised_beats_baseline", "controller_2_ten_percent_slower"}
    assert all(f.source and f.text for f in FINDINGS.values())


@pytest.mark.parametrize("fid, holds, fails", [
    ("p_star_best_geometry", _thrust(), _thrust({(25.0, 140.0): 1.3})),
    ("controller_1_best_2_second", _thrust(), _thrust(per_controller=(8e-3, 10e-3, 2e-3))),
    ("controller_1_best_2_second", _thrust(), _thrust(per_controller=(10e-3, 2e-3, 8e-3))),
    ("controller_3_poor", _thrust(), _thrust(per_controller=(10e-3, 8e-3, 6e-3))),
    ("good_region", _thrust(), _thrust({(50.0, 80.0): 1.5})),
    ("optimised_beats_baseline", _speed(), _speed(base=(9e-3, 9.5e-3))),   # controller 2: 14.4 / 9.5 < 1.6
    ("controller_2_ten_percent_slower", _speed(), _speed(opt=(16e-3, 16e-3))),  # not slower
    ("controller_2_ten_percent_slower", _speed(), _speed(opt=(16e-3, 12e-3))),  # 25 % slower
])
def test_predicate_true_and_false(fid, holds, fails):
    assert FINDINGS[fid].evaluate(holds) is True
    assert FINDINGS[fid].evaluate(fails) is False


def test_missing_design_is_not_evaluated():
    res = _thrust()
    del res["thrust"][(40.0, 120.0, 1)]
    assert FINDINGS["p_star_best_geometry"].evaluate(res) is None
    assert FINDINGS["optimised_beats_baseline"].evaluate(res) is None  # no rod speeds at all


@pytest.mark.parametrize("text, needle", [
    ('schema = "x"', "schema must be 'featherstar-findings-1'"),
    ('schema = "featherstar-findings-1"\n[[finding]]\nid = "a"\ntext = "t"\nsource = "s"\nkind = "vibes"\n'
     'quantity = "thrust"', "kind must be one of"),
    ('schema = "featherstar-findings-1"\n[[finding]]\nid = "a"\ntext = "t"\nsource = "s"\nkind = "best_design"\n'
     'quantity = "thrust"\ndesigns = []', "lacks controller, expect"),
])
def test_bad_findings_file(text, needle):
    with pytest.raises(ValueError, match=needle.replace("(", r"\(")):
        load_findings(text)
