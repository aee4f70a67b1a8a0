"""The fit's reported std of E against its across-seed scatter on the rig twin (issue 9), before
and after the covariance's Jacobian became a local regression over +-COV_HALF_WIDTH.

The twin ``sim://?rig=1&model=FILE`` (hidden E 1.9 GPa, drag scale 1.3; ``report.calibrate
.measure_twin``: 3 repeats of 2 periods, 64 tare samples, 2 mN a sample) measures 2 geometries x 2
strokes per seed; E is fitted with the drag scale known, from the files alone, 10 periods. The
least-squares point does not depend on the covariance's Jacobian, so "before" is the std the old
forward difference (FD_STEP = 1e-4 of the scale) gives at the same point, "after" the reported one.
The baseline timing in the same process: the old Jacobian's batch (2 points) against the new (5).

    .venv/bin/python benchmarks/bench_calibrate_std.py [--seeds 8] [--sweep-seeds 2] [--json out.json]

Seeds whose fit stops off a jump show no difference; the sweep shows what the std would have been
had the fit stopped at any of 21 points within +-0.01 GPa of its point (the minimiser stops on
jumps: the cost has a kink there).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from featherstar.calibrate import fit as fit_module
from featherstar.calibrate.readers import load_data
from featherstar.device.errors import DeviceError
from featherstar.feather import SimulationOptions
from featherstar.model import save_model
from featherstar.model.modelfile import model_from_dict
from featherstar.report.calibrate import CYCLES, TRUTH, measure_twin
from featherstar.stroke import Stroke

GEOMETRIES = [(25.0, 120.0), (40.0, 140.0)]
STROKES = [Stroke(0.1, 0.5, 0.0), Stroke(0.2, 0.3, 0.1)]


def _forward_std(data, known, opts, x) -> tuple[float, float]:
    """The old covariance: a forward difference of FD_STEP x scale at ``x``; and its batch's time [s]."""
    names = ("modulus_gpa",)
    ev = fit_module.Evaluator(data, names, known, opts)
    obj = fit_module.Objective(data)
    step = fit_module.FD_STEP * 1.0
    t = time.perf_counter()
    r = np.array([obj.residuals(p) for p in ev(np.array([[x], [x + step]]))])
    dt = time.perf_counter() - t
    j = (r[1] - r[0]) / step
    return float(1 / np.sqrt(j @ j)), dt


def _regression_std(data, known, opts, x) -> float:
    """The new covariance's std at ``x`` (the fit's ``stencil_jacobian``)."""
    ev = fit_module.Evaluator(data, ("modulus_gpa",), known, opts)
    obj = fit_module.Objective(data)
    j, _ = fit_module.stencil_jacobian(lambda p: np.array([obj.residuals(q) for q in ev(p)]), np.array([x]),
                                       np.ones(1), np.array([0.3]), np.array([5.0]))
    return float(1 / np.sqrt(np.sum(j ** 2)))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--sweep-seeds", type=int, default=2,
                    help="seeds whose std is also evaluated at 21 points within +-0.01 GPa of the fit")
    args = ap.parse_args()
    opts = SimulationOptions(cycles=CYCLES)
    known = model_from_dict({"feather": {"drag_scale": TRUTH["drag_scale"]}}, None)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        truth_file = save_model(model_from_dict({"feather": dict(TRUTH)}, None), Path(tmp) / "truth.toml")
        for seed in range(args.seeds):
            folder = Path(tmp) / f"s{seed}"
            folder.mkdir()
            t = time.perf_counter()
            try:
                files = measure_twin(folder, truth_file, GEOMETRIES, STROKES, seed=100 * seed)
            except DeviceError as exc:  # the twin's watchdog on a loaded machine: once more
                if "WATCHDOG" not in str(exc):
                    raise
                print(f"seed {seed}: the twin stalled ({exc}); measuring again", file=sys.stderr)
                for f in folder.iterdir():
                    f.unlink()
                files = measure_twin(folder, truth_file, GEOMETRIES, STROKES, seed=100 * seed)
            data = load_data(files)
            t_twin = time.perf_counter() - t
            t = time.perf_counter()
            res = fit_module.fit(data, ("modulus_gpa",), model=known, options=opts)
            t_fit = time.perf_counter() - t
            old, t_old = _forward_std(data, known, opts, float(res.best[0]))
            # the new covariance's batch alone, timed the same way (memo bypassed: a fresh Evaluator)
            ev = fit_module.Evaluator(data, ("modulus_gpa",), known, opts)
            obj = fit_module.Objective(data)
            t = time.perf_counter()
            fit_module.stencil_jacobian(lambda p: np.array([obj.residuals(q) for q in ev(p)]), res.best,
                                        np.ones(1), np.array([0.3]), np.array([5.0]))
            t_new = time.perf_counter() - t
            sweep = {}
            if seed < args.sweep_seeds:  # the std had the fit stopped anywhere within +-0.01 GPa
                pts = float(res.best[0]) + np.linspace(-0.01, 0.01, 21)
                olds = [_forward_std(data, known, opts, float(p))[0] for p in pts]
                news = [_regression_std(data, known, opts, float(p)) for p in pts]
                sweep = {"before_min": min(olds), "before_max": max(olds), "after_min": min(news),
                         "after_max": max(news)}
                print(f"seed {seed}: std over E = fit +-0.01 (21 points): before {min(olds):.5f}-{max(olds):.5f}, "
                      f"after {min(news):.5f}-{max(news):.5f}", file=sys.stderr, flush=True)
            rows.append({"seed": seed, "sweep": sweep, "E_gpa": float(res.best[0]), "std_after": float(res.std[0]),
                         "std_before": old, "reduced_chi_square": res.reduced_chi_square,
                         "twin_s": t_twin, "fit_s": t_fit, "jac_before_s": t_old, "jac_after_s": t_new})
            r = rows[-1]
            print(f"seed {seed}: E {r['E_gpa']:.5f} GPa, std before {old:.5f}, after {r['std_after']:.5f}, "
                  f"chi2_red {r['reduced_chi_square']:.2f} (twin {t_twin:.0f} s, fit {t_fit:.0f} s)",
                  file=sys.stderr, flush=True)
    e = np.array([r["E_gpa"] for r in rows])
    before = np.array([r["std_before"] for r in rows])
    after = np.array([r["std_after"] for r in rows])
    scatter = float(np.std(e, ddof=1))
    summary = {"seeds": len(rows), "E_mean_gpa": float(e.mean()), "E_scatter_gpa": scatter,
               "std_before_median": float(np.median(before)), "std_before_min": float(before.min()),
               "std_after_median": float(np.median(after)), "std_after_min": float(after.min()),
               "std_after_max": float(after.max()),
               "worst_ratio_before": float(max(scatter / before.min(), before.max() / scatter)),
               "worst_ratio_after": float(max(scatter / after.min(), after.max() / scatter)),
               "jacobian_time_ratio_after_vs_before": float(np.median([r["jac_after_s"] / r["jac_before_s"]
                                                                       for r in rows])),
               "rows": rows}
    print(f"E over {len(rows)} seeds: mean {e.mean():.5f} GPa, scatter (sd) {scatter:.5f}")
    print(f"std before (forward 1e-4): median {np.median(before):.5f}, min {before.min():.5f}, "
          f"worst ratio to the scatter {summary['worst_ratio_before']:.1f}")
    print(f"std after (regression +-{fit_module.COV_HALF_WIDTH:g}): median {np.median(after):.5f}, "
          f"range {after.min():.5f}-{after.max():.5f}, worst ratio {summary['worst_ratio_after']:.2f}")
    print(f"covariance Jacobian batch time, after / before (same process): "
          f"{summary['jacobian_time_ratio_after_vs_before']:.2f}")
    swept = [r["sweep"] for r in rows if r["sweep"]]
    if swept:
        print(f"std within +-0.01 GPa of the fits ({len(swept)} seeds, 21 points each): before "
              f"{min(w['before_min'] for w in swept):.5f}-{max(w['before_max'] for w in swept):.5f}, after "
              f"{min(w['after_min'] for w in swept):.5f}-{max(w['after_max'] for w in swept):.5f}")
    if args.json:
        args.json.write_text(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
