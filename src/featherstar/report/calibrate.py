"""Report section: calibration (issue 9). Identification on the rig twin with a hidden truth, the
source's findings with the defaults and with the parameters satisfying most, and the source's
Fig. 5 layout of twin-measured beside simulated thrust.

The twin (``sim://?rig=1&model=FILE``) measures feathers whose model (TRUTH) only the twin sees,
with its load-cell noise, through ``featherstar.rig.measure``; the files are fitted by
``featherstar.calibrate.fit`` from the files alone. Quick: 2 geometries x 2 strokes, E fitted with
the drag scale known (4 designs separate the pair only loosely), the findings on E alone (4 points,
4 cycles). Full: 3 geometries x 3 strokes, E and the drag scale; the findings over the whole
plausible grid (``findings_search.GRID``, 10 cycles). The findings' simulations are kept in
``calibrate_findings_store.sqlite`` in the report folder, so a rerun of the report costs only the
twin.
"""

from __future__ import annotations

import logging
import tempfile
from pathlib import Path
from typing import Any

from featherstar.report.section import Section

log = logging.getLogger(__name__)

#: The hidden truth the twin's load cell follows (issue 9's example).
TRUTH = {"modulus_gpa": 1.9, "drag_scale": 1.3}
#: Issue 9's bound on a recovered parameter (from 5 x 3 designs); the quick run's is looser (4 designs).
RECOVERY_TOL = {"quick": 0.05, "full": 0.03}
#: The twin runs on its virtual clock (``sim://?clock=virtual``): board time advances with the
#: simulated samples, not the host's wall clock, so its noise (from the seed) and every number of
#: this section are the same on any machine, under any load, run after run.
CLOCK = "virtual"
#: The twin's feather simulation (FeatherThrust's default) and so the fit's: 10 stroke periods.
CYCLES = 10


def _plan(quick: bool, full_findings: bool = False) -> dict[str, Any]:
    """The section's work: twin designs, fitted names, the findings grid and its rod-swim mode.

    By default the findings search is coarse: the E x drag-scale grid (``findings_search.QUICK_GRID``,
    12 points, the two parameters the twin identifies) at 10 periods, rod swims on its axes; its
    full grid (``findings_search.GRID``: 72 points, every rod swim, about 100 s more on 2 cores) runs
    with ``featherstar reproduce --full-findings``."""
    from featherstar.calibrate.findings import search as findings_search
    from featherstar.stroke import Stroke

    if quick:
        return {"geometries": [(25.0, 120.0), (40.0, 140.0)],
                "strokes": [Stroke(0.1, 0.5, 0.0), Stroke(0.2, 0.3, 0.1)], "fit": ("modulus_gpa",),
                "grid": {"modulus_gpa": (0.8, 1.3, 1.9, 3.0), "drag_scale": (1.0,),
                         "added_mass_coefficient": (1.0,), "damping_time_s": (0.0,)}, "findings_cycles": 4,
                "rod": "axes"}
    return {"geometries": [(25.0, 120.0), (32.5, 130.0), (40.0, 140.0)],
            "strokes": [Stroke(0.1, 0.5, 0.0), Stroke(0.1, 1.0, 1.0), Stroke(0.5, 0.5, 0.5)],
            "fit": ("modulus_gpa", "drag_scale"),
            "grid": findings_search.GRID if full_findings else findings_search.QUICK_GRID, "findings_cycles": 10,
            "rod": "all" if full_findings else "axes", "full_findings": full_findings}


def measure_twin(folder: Path, truth_file: Path, geometries, strokes, seed: int = 0) -> list[Path]:
    """Rig-twin measurements (netCDF, as ``rig measure`` writes) of every geometry x stroke."""
    from featherstar.device import Device
    from featherstar.feather import MODEL_VERSION
    from featherstar.netcdf import write_netcdf
    from featherstar.rig import measure

    paths = []
    for g, (w, l) in enumerate(geometries):
        url = f"sim://?rig=1&seed={seed + g}&clock={CLOCK}&eeprom=off&width_mm={w:g}&length_mm={l:g}&model={truth_file}"
        with Device(url) as dev:
            for c, stroke in enumerate(strokes):
                ds = measure(dev, stroke, cycles=2, repeats=3, tare_samples=64, geometry_mm=(w, l))
                path = folder / f"twin_g{g + 1}_c{c + 1}.nc"
                firmware = ".".join(str(v) for v in dev.info.firmware) if dev.info is not None else None
                write_netcdf(ds, path, history="featherstar reproduce (calibration section: rig twin)",
                             model_version=MODEL_VERSION, firmware_version=firmware)
                paths.append(path)
    return paths


def identification(out_dir: Path, plan: dict[str, Any], model=None) -> dict[str, Any]:
    """Measure on the twin, fit from the files, compare; the numbers and the figure's path.

    The simulation beside the twin's measurements is the defaults', or ``model``'s (a model file)
    when given; the fit itself starts from the defaults and sees only the files."""
    from featherstar.calibrate.compare import compare_thrust
    from featherstar.calibrate.data import Measurement
    from featherstar.calibrate.figures import grouped_bars
    from featherstar.calibrate.pipeline import calibrate_feather
    from featherstar.feather import SimulationOptions
    from featherstar.model import save_model
    from featherstar.model.modelfile import model_from_dict

    opts = SimulationOptions(cycles=CYCLES)
    known = {k: v for k, v in TRUTH.items() if k not in plan["fit"]}
    base = model_from_dict({"feather": known}, None) if known else None
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        truth_file = save_model(model_from_dict({"feather": dict(TRUTH)}, None), folder / "truth.toml")
        paths = measure_twin(folder, truth_file, plan["geometries"], plan["strokes"])
        # the same call as `featherstar calibrate feather --data FILES --fit ...`: the model file it
        # makes (values with their std, the files' SHA-256 and this note) is the one kept
        cal = calibrate_feather(paths, plan["fit"], folder / "fit", model=base, cycles=CYCLES, figures=False,
                                note="featherstar reproduce, calibration section: the rig twin's files",
                                progress=None)
    data = [m for m in cal.data if isinstance(m, Measurement)]  # the rig files hold thrust only
    res, fitted = cal.fit, cal.model
    save_model(fitted, out_dir / "calibrate_twin_model.toml")
    at_defaults = compare_thrust(data, model, opts)
    at_fit = compare_thrust(data, fitted, opts)
    fig = grouped_bars(data, [d["simulated_N"] for d in at_fit["designs"]], out_dir / "calibrate_twin_bars.png",
                       "rig twin (hidden truth) vs simulation with the fitted parameters")
    errors = {n: float(v / TRUTH[n] - 1) for n, v in zip(res.names, res.best)}
    return {"truth": TRUTH, "fitted": res.fitted(), "std": dict(zip(res.names, map(float, res.std))),
            "std_scaled": dict(zip(res.names, map(float, res.std_scaled))), "warnings": list(res.warnings),
            "elements": res.elements,
            "known": known, "relative_error": errors, "designs": len(data), "simulations": res.simulations,
            "reduced_chi_square": res.reduced_chi_square, "converged": res.converged,
            "ratio_median_defaults": at_defaults["ratio_median"], "ratio_median_fitted": at_fit["ratio_median"],
            "spearman_fitted": at_fit["rank_agreement"]["spearman"],
            "designs_table": [{"label": d["label"], "measured_N": d["measured_N"], "sigma_N": d["sigma_N"],
                               "defaults_N": a["simulated_N"], "fitted_N": d["simulated_N"]}
                              for d, a in zip(at_fit["designs"], at_defaults["designs"])],
            "figure": fig.name}


def findings(out_dir: Path, plan: dict[str, Any], model=None) -> dict[str, Any]:
    """The findings search over the plan's grid (stored in the report folder) and its summary.

    With ``model`` (a model file) the search runs on it: a grid key the model sets is held at the
    model's value instead of searched (the file's value would otherwise be overwritten)."""
    from featherstar.calibrate.findings import search as findings_search
    from featherstar.calibrate.findings.table import load_findings
    from featherstar.calibrate.findings.report import summarize

    fs = load_findings()
    grid = dict(plan["grid"])
    if model is not None:
        grid = {k: ((model.value(k),) if k in model.feather else v) for k, v in grid.items()}
        model = _without(model, list(grid))
    result = findings_search.search(fs, grid, cycles=plan["findings_cycles"], model=model,
                                    store=out_dir / "calibrate_findings_store.sqlite", rod=plan["rod"])
    return summarize(fs, result)


def _without(model, keys: list[str]):
    """``model`` without the feather keys ``keys`` (the grid holds them), or None if nothing is left."""
    import dataclasses

    feather = {k: v for k, v in model.feather.items() if k not in keys}
    if not feather and model.drag is None and not model.body:
        return None
    return dataclasses.replace(model, feather=feather)


def _yes(v) -> str:
    return "not evaluated" if v is None else "yes" if v else "no"


def reproduce_section(out_dir: Path, quick: bool, model=None, full_findings: bool = False) -> Section:
    """The calibration section (see the module docstring); ``model`` (featherstar.model.Model or
    None): the simulations set beside the twin and the findings search run on it;
    ``full_findings``: the findings search over its whole grid (``_plan``)."""
    plan = _plan(quick, full_findings)
    ident = identification(out_dir, plan, model)
    found = findings(out_dir, plan, model)
    tol = RECOVERY_TOL["quick" if quick else "full"]
    ident["tolerance"] = tol
    ident["within_tolerance"] = all(abs(e) <= tol for e in ident["relative_error"].values())
    # the truth inside each fitted value's 95 % interval (1.96 std of the Jacobian's covariance; the
    # scaled std where the reduced chi-square is above 1)
    for key, std in (("truth_in_95_interval", "std"), ("truth_in_95_interval_scaled", "std_scaled")):
        ident[key] = {n: bool(abs(ident["fitted"][n] - TRUTH[n]) <= 1.96 * ident[std][n])
                      if ident["fitted"][n] is not None else False for n in ident["relative_error"]}
    lines = [
        "The rig twin (`sim://?rig=1&clock=virtual&model=FILE`: board time advances with the simulated samples, "
        "so its noise and these numbers are the same on every run and machine) measured "
        f"{ident['designs']} designs ({len(plan['geometries'])} geometries x {len(plan['strokes'])} strokes, "
        "3 repeats of 2 periods, load-cell noise) of a feather with a hidden truth "
        + ", ".join(f"{k} = {v:g}" for k, v in TRUTH.items())
        + "; the fit saw only the files" + (f" (held known: {', '.join(ident['known'])})" if ident["known"] else "")
        + ".", "",
        "| parameter | truth | fitted | std | std x sqrt(chi2_red) | error | truth in 95 % interval (std / scaled) |",
        "|---|---|---|---|---|---|---|"]
    for n, e in ident["relative_error"].items():
        v = ident["fitted"][n]
        lines.append(f"| {n} | {TRUTH[n]:g} | {'not identifiable' if v is None else f'{v:.4g}'} | "
                     f"{ident['std'][n]:.2g} | {ident['std_scaled'][n]:.2g} | {100 * e:+.2f} % | "
                     f"{_yes(ident['truth_in_95_interval'][n])} / {_yes(ident['truth_in_95_interval_scaled'][n])} |")
    lines += ["", f"Within {100 * tol:g} % of the truth: {_yes(ident['within_tolerance'])}; "
              f"{ident['simulations']} simulations at N = {ident['elements']} elements; reduced chi-square "
              f"{ident['reduced_chi_square']:.2f} (the scaled std is std x sqrt(max(1, reduced chi-square))). "
              + "".join(f"Warning: {w}. " for w in ident["warnings"]) +
              f"Median simulated / twin thrust: {ident['ratio_median_defaults']:.3f} with the "
              f"{'model file' if model is not None else 'defaults'}, "
              f"{ident['ratio_median_fitted']:.3f} with the fitted values.", "",
              f"![twin vs simulation]({ident['figure']})", "",
              "### The source's findings", "",
              f"Searched {found['points']} parameter sets ("
              + "; ".join(f"{k} {', '.join(f'{x:g}' for x in v)}" for k, v in found["grid"].items())
              + f"), {found['cycles']} periods. Best (most findings at once): "
              + ", ".join(f"{k} {v:g}" for k, v in found["best"]["params"].items())
              + f", {found['best']['count']} of {found['best']['of']}. The rod-speed findings: the source's rod swim "
              f"(single ring, servo on, 1 m tank, steady speed after {found['rod']['duration_s']:g} s) at "
              f"{found['rod']['points']} of the points ({found['rod']['mode']}), {found['rod']['swum']} runs swum, "
              f"{found['rod']['reused']} from the store.", "",
              "| finding | source | holds with defaults? | holds with the best parameters? | holds at |",
              "|---|---|---|---|---|"]
    for f in found["findings"]:
        where = f"{f['holds_at_points']} / {f['evaluated_at_points']}" if f["evaluated"] else "-"
        lines.append(f"| {f['text']} | {f['source']} | {_yes(f['holds_with_defaults'])} | "
                     f"{_yes(f['holds_with_best'])} | {where} |")
    lines += [""] + [f"- {v}" for v in found["verdict"]]
    if quick:
        lines += ["", "_Quick run: E only on the findings grid; the full report searches the whole plausible "
                  "grid (E, drag scale, added mass, damping)._"]
    elif not full_findings:
        lines += ["", f"_Coarse findings search: E x drag scale ({found['points']} points, rod swims on the grid's "
                  "axes). `featherstar reproduce --full-findings` searches the whole plausible grid (E, drag "
                  "scale, added mass, damping: 72 points, every rod swim)._"]
    data = {"identification": ident, "full_findings": bool(full_findings),
            "findings": {k: found[k] for k in ("grid", "points", "cycles", "best", "together", "all_hold_together",
                                               "verdict")}
            | {"rod": found["rod"],
               "table": [{k: f[k] for k in ("id", "source", "evaluated", "evaluated_at_points", "holds_with_defaults",
                                            "holds_with_best", "holds_at_points", "seen_at_defaults")}
                         for f in found["findings"]]}}
    return Section("Calibration: the models from measurements", "\n".join(lines), data)
