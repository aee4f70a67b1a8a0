"""How large the covariance Jacobian's stencil should be: the prediction's jumps (where the
simulation's step count changes with E) against the curvature, for a rig design (issue 9).

The design the jump was found on: 40 x 140 mm, controller 1 (0.1, 0.5, 0 s), drag scale 1.3, 10
periods, its rig samples at 80/s over 3 repeats x 2 periods with millisecond stamps (as ``rig
measure`` writes them), predicted by ``calibrate.predict`` as the fit does. Printed:

- the prediction on a fine grid of E (1.82-1.98 GPa, 5e-4 apart): the step count's changes and the
  jumps there (the prediction less a smooth degree-5 fit);
- per stencil, the derivative's error against that smooth fit's, worst over E in 1.88-1.92: a
  forward difference of FD_STEP (the old covariance), central differences and the 5-point
  regression over +-h; and the truncation error alone (the same stencils on a smooth fit over 1.5-2.3
  GPa, so from the curvature only);
- the baseline in the same process: the time of one forward-difference batch (2 points) against
  the regression's (5 points).

    .venv/bin/python benchmarks/bench_calibrate_jacobian.py
"""

from __future__ import annotations

import time

import numpy as np

from featherstar.calibrate import fit as fit_module
from featherstar.calibrate.data import Measurement
from featherstar.calibrate.predict import predict
from featherstar.feather import FeatherParams, SimulationOptions, simulate
from featherstar.model.modelfile import model_from_dict
from featherstar.stroke import Stroke

STROKE = Stroke(0.1, 0.5, 0.0)
OPTS = SimulationOptions(cycles=10)
MODEL = model_from_dict({"feather": {"drag_scale": 1.3}}, None)


def _rig_measurement() -> Measurement:
    period = STROKE.period
    rng = np.random.default_rng(3)
    phases = []
    for _ in range(3):  # repeats, each starting at a random sample time, 2 periods at 80/s
        t0 = rng.uniform(0, 1 / 80)
        t = t0 + np.arange(int(2 * period * 80)) / 80
        stamp = (np.floor(t * 1e3) + 0.5) * 1e-3  # whole ms, predicted at the middle of the ms
        phases.append(np.mod(stamp / period, 1.0))
    return Measurement(40.0, 140.0, STROKE, 0.01, 2e-4, phases=np.concatenate(phases))


def main() -> None:
    m = _rig_measurement()
    names = ("modulus_gpa",)
    predict([m], names, [[1.9]], MODEL, OPTS)  # compile
    fine = np.round(np.arange(1.82, 1.98 + 1e-9, 5e-4), 6)
    t = time.perf_counter()
    y = predict([m], names, fine[:, None], MODEL, OPTS)[:, 0]
    t_fine = time.perf_counter() - t
    feathers = [FeatherParams.from_mm(40, 140, youngs_modulus=e * 1e9, drag_scale=1.3) for e in fine]
    steps = np.asarray(simulate(feathers, [STROKE] * len(fine), OPTS).steps.values)
    u = fine - 1.9
    poly = np.polynomial.Polynomial.fit(u, y, 5)
    resid = y - poly(u)
    changes = np.flatnonzero(np.diff(steps) != 0)
    jumps = np.diff(resid)[changes]
    slope = poly.deriv()(0.0)
    print(f"design 40x140 mm, controller 1, drag 1.3, {OPTS.cycles} periods, {m.phases.size} rig samples; "
          f"{fine.size} points in {t_fine:.1f} s")
    print(f"dT/dE at 1.9 GPa (smooth fit): {slope * 1e3:.3f} mN/GPa; step count {steps.min()}-{steps.max()}, "
          f"{changes.size} changes over 0.16 GPa (every {0.16 / max(1, changes.size):.4f} GPa)")
    if changes.size:
        print(f"jumps at those changes: |median| {np.median(np.abs(jumps)) * 1e6:.1f} uN, max "
              f"{np.abs(jumps).max() * 1e6:.1f} uN, mean {jumps.mean() * 1e6:+.1f} uN; "
              f"scatter about the smooth fit elsewhere {np.std(np.delete(np.diff(resid), changes)) * 1e6:.2f} uN")
    # wide grid for the curvature alone
    wide = np.round(np.arange(1.5, 2.3 + 1e-9, 0.01), 6)
    yw = predict([m], names, wide[:, None], MODEL, OPTS)[:, 0]
    smooth_w = np.polynomial.Polynomial.fit(wide - 1.9, yw, 9)
    centres = fine[(fine >= 1.88 - 1e-9) & (fine <= 1.92 + 1e-9)]
    # forward differences of FD_STEP on the simulation (extra points)
    fd = fit_module.FD_STEP
    y_fd = predict([m], names, (centres + fd)[:, None], MODEL, OPTS)[:, 0]
    y_c = np.interp(centres, fine, y)
    err_fd = (y_fd - y_c) / fd / slope - 1
    print(f"\n{'stencil':<28} {'worst |error| 1.88-1.92':>24} {'median':>8} {'truncation only':>16}")
    print(f"{'forward 1e-4 (before)':<28} {np.abs(err_fd).max():>24.3f} {np.median(np.abs(err_fd)):>8.3f} "
          f"{'-':>16}")
    lookup = {round(e, 6): v for e, v in zip(fine, y)}
    ref = poly.deriv()(centres - 1.9)
    for h in (1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 3e-2, 4e-2, 5e-2, 6e-2):
        offs = np.array([-1.0, -0.5, 0.0, 0.5, 1.0])
        design = np.column_stack([np.ones(5), offs, offs ** 2])
        row = np.linalg.pinv(design)[1]
        errs_r, errs_c, trunc = [], [], []
        for c, rd in zip(centres, ref):
            pts = [round(c + o * h, 6) for o in offs]
            if all(p in lookup for p in pts):
                vals = np.array([lookup[p] for p in pts])
                errs_r.append(row @ vals / h / rd - 1)
                errs_c.append((vals[-1] - vals[0]) / (2 * h) / rd - 1)
            sw = smooth_w(np.array([c + o * h for o in offs]) - 1.9)
            trunc.append(row @ sw / h / smooth_w.deriv()(c - 1.9) - 1)
        t_max = np.abs(trunc).max()
        for label, errs in ((f"regression 5 pts +-{h:g}", errs_r), (f"central +-{h:g}", errs_c)):
            if errs:
                print(f"{label:<28} {np.abs(errs).max():>24.4f} {np.median(np.abs(errs)):>8.4f} {t_max:>16.1e}")
            else:
                print(f"{label:<28} {'(outside the fine grid)':>24} {'':>8} {t_max:>16.1e}")
    # the baseline in the same process: one batch of each Jacobian
    x = np.array([1.9])
    ev = fit_module.Evaluator([m], names, MODEL, OPTS)
    obj = fit_module.Objective([m])
    t = time.perf_counter()
    ev(np.array([[1.9001], [1.9002]]))
    t_fd = time.perf_counter() - t
    t = time.perf_counter()
    fit_module.stencil_jacobian(lambda p: np.array([obj.residuals(q) for q in ev(p)]), x, np.ones(1),
                                np.array([0.3]), np.array([5.0]))
    t_reg = time.perf_counter() - t
    print(f"\none design's covariance batch: forward {t_fd:.2f} s, regression {t_reg:.2f} s "
          f"(ratio {t_reg / t_fd:.2f}; noisy on a shared machine)")


if __name__ == "__main__":
    main()
