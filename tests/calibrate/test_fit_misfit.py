"""Uncertainties that say when the model does not fit (issue 19), on data the 10-element chain
cannot fit exactly (``misfit_truth``: a perturbed drag law, a finer chain).

- Perturbed drag law, 10 seeds: the unscaled std (the data's standard errors taken as right)
  leaves the truth outside its 95 % interval in many seeds; std x sqrt(reduced chi-square) covers
  it in (nearly) every seed, and a chi-square noise cannot explain carries a warning.
- Finer chain: the chi-square sees nothing (the 10-element chain fits 20-element data well with a
  shifted E), so only the refit at 2N shows the discretisation's bias; std_total covers the truth
  where std does not, and the 2N fit recovers it.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from featherstar.calibrate.discretisation import check_discretisation
from featherstar.calibrate.fit import SimulationOptions, fit
from featherstar.stroke import Stroke
from misfit_truth import CYCLES, TRUE_MODULUS_GPA, misfit_measurements

Z95 = 1.96
OPTS = SimulationOptions(cycles=CYCLES)


def _covers(value, std):
    return abs(value - TRUE_MODULUS_GPA) <= Z95 * std


@pytest.fixture(scope="module")
def drag_fits():
    return [fit(misfit_measurements(seed, drag_spread=0.10), ["modulus_gpa"], options=OPTS) for seed in range(10)]


def test_scaled_std_covers_the_truth_where_the_unscaled_does_not(drag_fits):
    unscaled = [_covers(r.best[0], r.std[0]) for r in drag_fits]
    scaled = [_covers(r.best[0], r.std_scaled[0]) for r in drag_fits]
    assert sum(scaled) >= 9, [(r.best[0], r.std_scaled[0]) for r in drag_fits]
    assert sum(unscaled) <= 6, [(r.best[0], r.std[0]) for r in drag_fits]
    assert any(s and not u for s, u in zip(scaled, unscaled))


def test_scaling_follows_the_chi_square_and_never_narrows(drag_fits):
    for r in drag_fits:
        factor = np.sqrt(max(1.0, r.reduced_chi_square))
        assert r.std_scaled[0] == pytest.approx(r.std[0] * factor, rel=1e-12)
        assert r.std_scaled[0] >= r.std[0]
        misfit = r.chi_square_p < 0.01
        assert bool(r.warnings) == (misfit and r.reduced_chi_square > 1)
        if r.warnings:
            assert "does not fit" in r.warnings[0] and f"{r.reduced_chi_square:.3g}" in r.warnings[0]
    assert sum(bool(r.warnings) for r in drag_fits) >= 5  # 10 % drag scatter against 0.9 % errors


def test_a_fitting_model_is_not_warned_about():
    r = fit(misfit_measurements(1), ["modulus_gpa"], options=OPTS)
    assert r.warnings == [] and r.reduced_chi_square < 3
    assert _covers(r.best[0], r.std[0])


@pytest.mark.validation
def test_discretisation_check_finds_the_bias_the_chi_square_misses():
    data = misfit_measurements(0, elements=20)
    r = fit(data, ["modulus_gpa"], options=OPTS)
    assert r.elements == 10 and r.warnings == []  # the misfit is invisible to the chi-square...
    assert not _covers(r.best[0], r.std_scaled[0])  # ...and the 10-element E misses the truth
    check = check_discretisation(data, r, options=OPTS)
    assert check.refined_elements == 20 and check.refined.elements == 20
    assert check.best_refined[0] == pytest.approx(TRUE_MODULUS_GPA, abs=Z95 * check.refined.std[0])
    assert check.shift[0] == pytest.approx(check.best_refined[0] - r.best[0])
    assert _covers(r.best[0], check.std_total[0])
    assert check.std_total[0] == pytest.approx(np.hypot(r.std_scaled[0], check.shift[0]))


def test_cli_elements_check_and_scaled_std_in_json(tmp_path, capsys, caplog):
    from featherstar.cli import main

    data = misfit_measurements(6, drag_spread=0.10)
    lines = ["width_mm,length_mm,rise_s,fall_s,hold_s,thrust_N,thrust_std_N,repeats"]
    for m in data:  # one repeat: thrust_std_N is the mean's standard error
        s: Stroke = m.stroke
        lines.append(f"{m.width_mm!r},{m.length_mm!r},{s.rise!r},{s.fall!r},{s.hold!r},{m.thrust_N!r},{m.sigma_N!r},1")
    csv = tmp_path / "thrust.csv"
    csv.write_text("\n".join(lines) + "\n")
    out = tmp_path / "fit"
    rc = main(["calibrate", "feather", "--data", str(csv), "--fit", "modulus_gpa", "--cycles", str(CYCLES),
               "--elements", "10", "--check-discretisation", "--no-figures", "--out", str(out), "--json"])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    s = json.loads(captured.out)
    assert s["elements"] == 10 and s["discretisation"]["refined_elements"] == 20
    assert s["std_scaled"]["modulus_gpa"] > 2 * s["std"]["modulus_gpa"]
    assert s["warnings"] and "does not fit" in s["warnings"][0] and "does not fit" in caplog.text  # the log: stderr
    assert s["std_total"]["modulus_gpa"] >= s["std_scaled"]["modulus_gpa"]
    model = (out / "model.toml").read_text()
    assert "jacobian_std" in model and "elements = 10" in model


def test_cli_refuses_a_bad_element_count(tmp_path, capsys):
    from featherstar.cli import main

    csv = tmp_path / "t.csv"
    csv.write_text("width_mm,length_mm,rise_s,fall_s,hold_s,thrust_N,thrust_std_N,repeats\n25,120,0.1,0.5,0,0.002,"
                   "0.0001,1\n")
    rc = main(["calibrate", "feather", "--data", str(csv), "--fit", "modulus_gpa", "--elements", "1",
               "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2 and "--elements" in err and "2" in err, err  # names the flag and the range
    assert not (tmp_path / "o").exists()  # refused before any work
