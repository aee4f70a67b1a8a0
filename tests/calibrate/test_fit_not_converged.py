"""A fit that stops on its evaluation limit is not reported as a success (a CLI fuzz found
`calibrate swim --controller 0.2,0.5,0` exiting 0 with a result written as if it had converged).

It exits EXIT_NOT_CONVERGED (5), names the limit and the last cost on stderr, writes its outputs
marked ``"converged": false``, and keeps its evaluations so a rerun with a larger
--max-evaluations resumes; a converging fit of the same data still exits 0.

Two ways to hit the limit: a hopeless start (swims recorded at controller 0.1,0.5,0 fitted as if
flown at 0.1,0.2,0: the best scan point sits on the start offset's bound and both local fits spend
their 40 evaluations there, measured), and ``--max-evaluations 1`` (least_squares stops after its
first evaluation whatever the data: its gradient test, gtol 1e-12, is the only earlier exit).
"""

from __future__ import annotations

import json
import tomllib

import pytest
import swim_truth as st

from featherstar.calibrate import convergence_cli as calibrate_cli
from featherstar.calibrate.least_squares import MAX_EVALUATIONS
from featherstar.cli import main
from featherstar.output import EXIT_NOT_CONVERGED

#: The controller the swims were recorded at, and a hopeless one to fit them with.
RIGHT, HOPELESS = "0.1,0.5,0", "0.1,0.2,0"


@pytest.fixture(scope="module")
def clean_swim(tmp_path_factory):
    """6 s of a noise-free top-and-side view (x, y, z) of the truth's swim at controller RIGHT."""
    cols = st.tracked(st.TRUTH, start_s=0.0, record_s=6.0, clock_origin_s=3.0)
    return st.write_csv(tmp_path_factory.mktemp("swim") / "clean.csv", cols)


def _swim(data, out, controller, *extra):
    return main(["calibrate", "swim", "--data", str(data), "--fit", "axial_drag", "--configuration",
                 st.CONFIGURATION, "--controller", controller, "--out", str(out), "--no-figures", *extra])


def test_the_cli_default_is_the_fits(capsys):
    assert calibrate_cli.MAX_EVALUATIONS == MAX_EVALUATIONS  # (the CLI does not import numpy to read it)
    assert main(["calibrate", "swim", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "--max-evaluations N" in text and f"{EXIT_NOT_CONVERGED} the fit did not converge" in text


def test_swim_fit_at_its_evaluation_limit_exits_5_marked_and_resumes(tmp_path, capsys, clean_swim):
    out = tmp_path / "cal"
    rc = _swim(clean_swim, out, HOPELESS, "--json")
    cap = capsys.readouterr()
    assert rc == EXIT_NOT_CONVERGED == 5
    assert "fit not converged" in cap.err and f"--max-evaluations {MAX_EVALUATIONS}" in cap.err
    assert "last cost" in cap.err and str(out / "swim_evaluations") in cap.err
    res = json.loads(cap.out)                       # the data still go to stdout
    assert res["converged"] is False and res["evaluations"] == res["max_evaluations"] == MAX_EVALUATIONS
    assert f"last cost {res['cost']:.6g}" in res["not_converged"] and f"last cost {res['cost']:.6g}" in cap.err
    assert json.loads((out / "fit.json").read_text())["converged"] is False
    assert tomllib.loads((out / "model.toml").read_text())["fit"]["converged"] is False
    swims = len(list((out / "swim_evaluations").glob("*.npz")))
    assert swims == res["simulations"] > 0         # every evaluated swim kept
    # the text report says so too
    assert _swim(clean_swim, out, HOPELESS) == EXIT_NOT_CONVERGED
    cap = capsys.readouterr()
    assert "converged False" in cap.out and "NOT CONVERGED: the fit stopped at its evaluation limit" in cap.out
    assert "fit not converged" in cap.err
    # a rerun with a larger limit resumes from the kept swims and finishes
    assert _swim(clean_swim, out, HOPELESS, "--json", "--max-evaluations", "400") == 0
    again = json.loads(capsys.readouterr().out)
    assert again["converged"] is True and again["not_converged"] is None
    assert again["evaluations"] > MAX_EVALUATIONS and again["simulations"] < swims


def test_swim_fit_that_converges_exits_0(tmp_path, capsys, clean_swim):
    assert _swim(clean_swim, tmp_path / "cal", RIGHT, "--json") == 0
    cap = capsys.readouterr()
    res = json.loads(cap.out)
    assert res["converged"] is True and res["not_converged"] is None and "not converged" not in cap.err
    assert res["fitted"]["axial_drag"] == pytest.approx(st.TRUTH["axial_drag"], abs=1e-4)
    # one evaluation is not enough for the same fit: refused as not converged, whatever the data
    assert _swim(clean_swim, tmp_path / "one", RIGHT, "--json", "--max-evaluations", "1") == EXIT_NOT_CONVERGED
    assert "--max-evaluations 1 residual evaluations" in capsys.readouterr().err


def test_feather_fit_at_its_evaluation_limit_exits_5_then_resumes(tmp_path, capsys):
    from calibrate_helpers import CONTROLLERS, CYCLES, simulator_csv_rows, write_csv

    truth = {"modulus_gpa": 1.9}  # the other values at their defaults, as the fit holds them
    data = write_csv(tmp_path / "truth.csv", simulator_csv_rows(truth, [(25.0, 120.0)], CONTROLLERS[:1]), std_N=4e-4)
    out = tmp_path / "fit"
    args = ["calibrate", "feather", "--data", str(data), "--fit", "modulus", "--out", str(out), "--cycles",
            str(CYCLES), "--start", "1.2", "--no-figures", "--json"]
    assert main([*args, "--max-evaluations", "1"]) == EXIT_NOT_CONVERGED
    cap = capsys.readouterr()
    res = json.loads(cap.out)
    assert res["converged"] is False and res["evaluations"] == 1
    assert "--max-evaluations 1 residual evaluations per local fit" in cap.err and "last cost" in cap.err
    assert str(out / "evaluations.jsonl") in cap.err and (out / "evaluations.jsonl").stat().st_size > 0
    assert tomllib.loads((out / "model.toml").read_text())["fit"]["converged"] is False
    # the default limit converges, reusing the points evaluated so far
    assert main(args) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["converged"] is True and again["fitted"]["modulus_gpa"] == pytest.approx(1.9, rel=1e-3)
