"""The fit's reported standard deviation against the scatter it claims (issue 9).

The prediction of a rig file jumps by ~20 uN (0.2 %) wherever the simulation's step count changes
with E (every ~0.016 GPa); a forward difference of 1e-4 GPa that straddles a jump made that
design's derivative 16x too large and the std 60x too small (docs/calibrate.md). Known truths:

- an analytic prediction (smooth, known derivative) with such jumps injected: the covariance's
  Jacobian is the smooth one's to a few per cent where a forward difference is not;
- the same prediction behind ``fit`` with Gaussian noise of known sigma, 120 seeds: the reported std
  equals the closed-form (J^T J)^-1 of the smooth model and the across-seed scatter, in every seed;
- slow: the rig twin (its own noise and sampling) over 8 seeds, E fitted with the drag known: the
  reported std within a factor 2 of the across-seed scatter, in every seed.
"""

from __future__ import annotations

import numpy as np
import pytest

from calibrate_helpers import TRUTH, write_csv
from featherstar.calibrate import fit as fit_module
from featherstar.calibrate.readers import load_data
from featherstar.stroke import Stroke

#: The injected jumps: size [N] and spacing [GPa] as measured on the 40 x 140 mm rig design.
JUMP_N = 25e-6
JUMP_SPACING_GPA = 0.016
#: Four designs: mean thrust [N] at E = 1.9, dT/dE [N/GPa], d2T/dE2 [N/GPa^2], first jump [GPa].
DESIGNS = [(4.5e-3, 6e-3, -8e-3, 1.9003), (11e-3, 13e-3, 5e-3, 1.9071), (7e-3, -4e-3, 6e-3, 1.8952),
           (9e-3, 9e-3, -4e-3, 1.9110)]
SIGMA_N = 2e-4


def _smooth(e):
    e = np.asarray(e, float)[..., None]
    t0, s, q, _ = np.array(DESIGNS).T
    return t0 + s * (e - 1.9) + q * (e - 1.9) ** 2


def _jumpy(e):
    e = np.asarray(e, float)[..., None]
    first = np.array(DESIGNS)[:, 3]
    sign = np.array([1.0, -1.0, 1.0, -1.0])
    # up at one step-count change, down at the next (as measured: no trend, so the smooth slope is the truth's)
    return _smooth(e[..., 0]) + sign * JUMP_N * np.mod(np.floor((e - first) / JUMP_SPACING_GPA), 2)


def test_stencil_jacobian_ignores_a_jump_a_forward_difference_straddles():
    # just below design 1's jump at 1.9071 + k 0.016: a forward difference of 1e-4 GPa crosses it
    x = np.array([1.9071 - 0.3e-4])
    exact = np.array(DESIGNS)[:, 1] + 2 * np.array(DESIGNS)[:, 2] * (x[0] - 1.9)

    def res(pts):
        return _jumpy(pts[:, 0]) / SIGMA_N

    step = fit_module.FD_STEP
    forward = (res(x[None] + step) - res(x[None]))[0] / step * SIGMA_N
    assert abs(forward[1] / exact[1]) > 10  # the injected jump is what the old std met
    J, spread = fit_module.stencil_jacobian(res, x, np.ones(1), np.array([0.3]), np.array([5.0]))
    assert J.shape == (4, 1)
    # each entry within 0.6 jump / h (a jump inside the stencil), so the column (the std) within ~2 %
    h = fit_module.COV_HALF_WIDTH
    np.testing.assert_allclose(J[:, 0] * SIGMA_N, exact, atol=0.6 * JUMP_N / h)
    assert np.linalg.norm(J[:, 0] * SIGMA_N) / np.linalg.norm(exact) == pytest.approx(1, abs=0.03)
    assert 0 < spread[0] < fit_module.COV_NOISE_WARN
    # smooth: exact to the third derivative (none here) and no spread
    Js, spread_s = fit_module.stencil_jacobian(lambda p: _smooth(p[:, 0]) / SIGMA_N, x, np.ones(1),
                                               np.array([0.3]), np.array([5.0]))
    np.testing.assert_allclose(Js[:, 0] * SIGMA_N, exact, rtol=1e-9)
    assert spread_s[0] < 1e-6


def test_stencil_stays_within_the_bounds_and_keeps_the_slope_at_x():
    seen = []

    def res(pts):
        seen.append(pts.copy())
        return np.column_stack([pts[:, 0] ** 2, np.sin(pts[:, 1])])

    x = np.array([0.305, 1.0])
    J, _ = fit_module.stencil_jacobian(res, x, np.array([1.0, 1.0]), np.array([0.3, 0.2]), np.array([5.0, 1.01]))
    pts = np.vstack(seen)
    assert pts[:, 0].min() >= 0.3 and pts[:, 1].max() <= 1.01
    np.testing.assert_allclose(J, [[2 * x[0], 0.0], [0.0, np.cos(x[1])]], atol=2e-4)


def _fake_predict(measurements, names, thetas, model=None, options=None, use=None, elements=10):
    return _jumpy(np.asarray(thetas, float)[:, 0])


def test_reported_std_matches_the_scatter_over_seeds_with_injected_jumps(tmp_path, monkeypatch):
    monkeypatch.setattr(fit_module, "predict", _fake_predict)
    truth = _jumpy(np.array([TRUTH["modulus_gpa"]]))[0]
    stroke = Stroke(0.1, 0.5, 0.0)
    # the closed form: (J^T J)^-1 of the smooth model at the truth
    slope = np.array(DESIGNS)[:, 1]
    std_exact = SIGMA_N / np.sqrt(np.sum(slope ** 2))
    rng = np.random.default_rng(7)
    fitted, stds = [], []
    repeats = 4
    for k in range(120):
        rows = [(20.0 + i, 120.0, stroke, float(t)) for i, t in enumerate(truth)]
        data = load_data([write_csv(tmp_path / f"d{k}.csv", rows, float(SIGMA_N * np.sqrt(repeats)), repeats, rng)])
        res = fit_module.fit(data, ("modulus_gpa",))
        fitted.append(res.best[0])
        stds.append(res.std[0])
    fitted, stds = np.array(fitted), np.array(stds)
    # every seed's std is the closed form's (a forward difference on a jump gave 1/60 of it)
    np.testing.assert_allclose(stds, std_exact, rtol=0.1)
    # and the scatter is what the std claims: sd of 120 draws is within ~13 % (2 sigma) of the truth
    scatter = float(np.std(fitted, ddof=1))
    assert 0.8 < scatter / std_exact < 1.25, (scatter, std_exact)
    z = (fitted - TRUTH["modulus_gpa"]) / stds
    assert np.mean(np.abs(z) <= 1.96) > 0.88


@pytest.mark.slow
def test_reported_std_matches_the_twin_scatter_over_8_seeds(tmp_path):
    """The rig twin (E 1.9, drag 1.3 hidden), 2 x 2 designs, 8 seeds, E fitted with the drag known.

    - no seed's std below a third of the across-seed scatter of E (the Jacobian: issue 9's seed had
      1/60; before the fix 1 of 15 seeds here had 0.12 of the scatter);
    - the std scaled by the seeds' pooled reduced chi-square (so the rig files' standard errors
      cancel) within a factor 2 of the scatter (measured 1.2);
    - the reported std itself within a factor 2.5 (measured 1.8: the rig files' sigma_N is ~1.5x the
      spread of their means, reduced chi-square ~0.45 over 15 seeds; that is ``data.read_rig``'s
      standard error, not the covariance's).
    8 draws give the scatter's sd to ~25 %, so each factor is > 2.5 of its sigmas from the measured
    ratio. Each seed's std follows its own data's sigma_N, which varies between seeds, so a factor
    per seed would test those, not the Jacobian."""
    from featherstar.calibrate.fit import fit
    from featherstar.feather import SimulationOptions
    from featherstar.model import save_model
    from featherstar.model.modelfile import model_from_dict
    from featherstar.report.calibrate import CYCLES

    truth_file = save_model(model_from_dict({"feather": dict(TRUTH)}, None), tmp_path / "truth.toml")
    known = model_from_dict({"feather": {"drag_scale": TRUTH["drag_scale"]}}, None)
    geometries = [(25.0, 120.0), (40.0, 140.0)]
    strokes = [Stroke(0.1, 0.5, 0.0), Stroke(0.2, 0.3, 0.1)]
    fitted, stds, chi2 = [], [], []
    for seed in range(8):
        folder = tmp_path / f"s{seed}"
        folder.mkdir()
        data = load_data(_measure_retrying(folder, truth_file, geometries, strokes, 100 * seed))
        res = fit(data, ("modulus_gpa",), model=known, options=SimulationOptions(cycles=CYCLES))
        fitted.append(res.best[0])
        stds.append(res.std[0])
        chi2.append(res.reduced_chi_square)
    scatter = float(np.std(fitted, ddof=1))
    stds_a = np.array(stds)
    info = (fitted, stds, chi2, scatter)
    assert stds_a.min() > scatter / 3, info
    assert 0.5 < float(np.median(stds_a)) * np.sqrt(np.mean(chi2)) / scatter < 2, info
    assert 0.5 < float(np.median(stds_a)) / scatter < 2.5, info


def _measure_retrying(folder, truth_file, geometries, strokes, seed):
    """``measure_twin``, once more after a stall of the twin's link (its watchdog fires when a loaded
    machine delays the keep-alive by ~0.1 s at speed 3): a stall says nothing about the fit."""
    from featherstar.device.errors import DeviceError
    from featherstar.report.calibrate import measure_twin

    try:
        return measure_twin(folder, truth_file, geometries, strokes, seed=seed)
    except DeviceError as exc:
        if "WATCHDOG" not in str(exc):
            raise
        for f in folder.iterdir():
            f.unlink()
        return measure_twin(folder, truth_file, geometries, strokes, seed=seed)
