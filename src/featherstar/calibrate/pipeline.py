"""``calibrate_feather``: the whole feather calibration as one library call -- load the data
files, fit, check the discretisation, sample the posterior, build the model file with its
provenance and write the outputs. ``featherstar calibrate feather`` only parses its flags into
this call and prints the result; the report's calibration section calls it too.

Outputs in ``out`` (written at the end, each atomically): ``model.toml`` (the fitted values with
their std, the data files' SHA-256, the command or note, the time), ``fit.json`` (the summary,
``result.fit_summary``), the figures unless ``figures=False``, and ``evaluations.jsonl`` (every
simulated point, so an interrupted calibration resumes without simulating them again).
"""

from __future__ import annotations

import dataclasses
import logging
import math
from pathlib import Path
from typing import Any, Callable, Sequence

from featherstar.calibrate.discretisation import DiscretisationCheck, check_discretisation
from featherstar.calibrate.fit import FitResult, fit
from featherstar.calibrate.least_squares import MAX_EVALUATIONS
from featherstar.calibrate.observations import DEFAULT_USE, check_use, parse_use
from featherstar.calibrate.readers import Item, load_observations
from featherstar.feather.params import DEFAULT_ELEMENTS

log = logging.getLogger(__name__)

#: The cache of evaluated points in ``out``.
EVALUATIONS = "evaluations.jsonl"
#: Output samples per cycle when the profile is fitted: the thrust of a 0.1 s rise peaks at ~50x its
#: mean, and the profile interpolated from 100 samples per cycle misses the truth's (simulated at
#: 400) by ~10x its noise's standard error (weighted RMS 7-9 against 0.8 at 400, measured on
#: tests/calibrate/profile_truth.py).
PROFILE_SAMPLES_PER_CYCLE = 400


@dataclasses.dataclass(frozen=True)
class DataSelection:
    """Which observations of the files a calibration fits, and how they are read.

    Attributes:
        use: the observation blocks, as ``--use`` text ("thrust,shape") or names (``observations.parse_use``;
            None: DEFAULT_USE).
        shape_design: the design of shape files that record none (``shape.data.parse_design``'s dict).
        shape_sigma_m: standard error of every shape coordinate [m] (replaces the files'), or None.
        tip_angle_sigma_deg: standard error of every tip angle [deg], or None.
    """

    use: str | Sequence[str] | None = None
    shape_design: dict[str, float] | None = None
    shape_sigma_m: float | None = None
    tip_angle_sigma_deg: float | None = None


@dataclasses.dataclass(frozen=True)
class FeatherCalibration:
    """What ``calibrate_feather`` made.

    Attributes:
        data: the items fitted (thrust measurements, shape series); fit: the least-squares result;
        discretisation: the 2N refit (or None); posterior: the PosteriorResult (or None);
        model: the fitted featherstar.model.Model (values with provenance); summary: fit.json's
        object; files: the paths written (model file first).
    """

    data: list[Item]
    fit: FitResult
    discretisation: DiscretisationCheck | None
    posterior: Any
    model: Any
    summary: dict[str, Any]
    files: list[str]

    @property
    def converged(self) -> bool:
        """The fit (and the 2N refit, if any) converged; else ``summary["not_converged"]`` says why."""
        return bool(self.summary["converged"])


def load_selection(paths: Sequence[str | Path], selection: DataSelection) -> tuple[list[Item], tuple[str, ...]]:
    """The items of ``paths`` and the blocks used, checked (ValueError naming the value)."""
    text = selection.use if selection.use is None or isinstance(selection.use, str) else ",".join(selection.use)
    use = parse_use(text)
    tip = selection.tip_angle_sigma_deg
    items = load_observations(paths, selection.shape_design, selection.shape_sigma_m,
                              math.radians(tip) if tip is not None else None)
    check_use(items, use)
    return items, use


def options_for(use: Sequence[str], cycles: int):
    """The simulation options of a calibration: ``cycles`` periods, and PROFILE_SAMPLES_PER_CYCLE
    output samples per cycle when the profile is fitted."""
    from featherstar.errors import require_int_at_least
    from featherstar.feather import SimulationOptions

    opts = SimulationOptions(cycles=require_int_at_least("cycles", cycles, 1))
    if "profile" in use and opts.samples_per_cycle < PROFILE_SAMPLES_PER_CYCLE:
        return dataclasses.replace(opts, samples_per_cycle=PROFILE_SAMPLES_PER_CYCLE)
    return opts


def calibrate_feather(paths: Sequence[str | Path], names: Sequence[str], out: str | Path, *, model=None,
                      selection: DataSelection = DataSelection(), cycles: int = 10,
                      elements: int = DEFAULT_ELEMENTS, discretisation: bool = False,
                      start: Sequence[float] | None = None, scan: bool = True, posterior=None,
                      figures: bool = True, note: str | None = None, max_evaluations: int = MAX_EVALUATIONS,
                      progress: Callable[[str], None] | None = log.info) -> FeatherCalibration:
    """Fit ``names`` (model-file keys, ``parameters.parse_fit``) to the data files ``paths`` and
    write the outputs into ``out`` (see the module docstring).

    Args:
        model: a featherstar.model.Model the fit starts from (its other values held), or None.
        selection: the observation blocks and how shape files are read.
        cycles, elements: stroke periods and chain elements of every simulation.
        discretisation: also refit at 2 x elements (``discretisation.check_discretisation``); the
            model file's std is then ``std_total``.
        start: start values (edge units) instead of the coarse scan; scan=False: from the defaults.
        posterior: ``posterior.cli.PosteriorSettings`` to sample the posterior too, or None.
        note: the provenance note of the fitted values (default: the equivalent command line).
        max_evaluations: residual evaluations each local fit may spend. A fit stopped on it is
            still written, marked ``converged`` false with ``not_converged`` saying why (the
            evaluated points stay in ``evaluations.jsonl``: a rerun with a larger limit resumes).

    Everything is checked before any simulation (ValueError naming the value).
    """
    from featherstar.calibrate.predict import series_fits
    from featherstar.calibrate.result import fit_summary, fitted_model
    from featherstar.io import write_json_atomic
    from featherstar.model import save_model

    names = tuple(names)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {str(out)!r} is a file, not a folder")
    if model is not None:
        from featherstar.model.modelfile import check_against_grid

        check_against_grid(model, names)
    if start is not None and len(start) != len(names):
        raise ValueError(f"start needs {len(names)} values ({', '.join(names)}), got {list(start)!r}")
    data, use = load_selection(paths, selection)
    opts = options_for(use, cycles)
    log.info("calibrate: fitting %s to %d measurements and series from %d files (%s)", ", ".join(names), len(data),
             len(paths), ",".join(use))
    out.mkdir(parents=True, exist_ok=True)
    cache = out / EVALUATIONS
    res = fit(data, names, model=model, options=opts, start=start, scan=scan, cache=cache, progress=progress,
              use=use, elements=elements, max_nfev=max_evaluations)
    check = (check_discretisation(data, res, model=model, options=opts, cache=cache, progress=progress)
             if discretisation else None)
    fits = series_fits(data, names, res.best, model, opts, use, res.elements)
    post, files = None, []
    if posterior is not None:
        from featherstar.calibrate.posterior import cli as posterior_cli

        post, files = posterior_cli.run(posterior, data, names, res, model, opts, out, figures)
    if note is None:
        note = f"featherstar calibrate feather --fit {','.join(names)} --elements {res.elements}"
    fitted = fitted_model(res, paths, model, note=note, posterior=post, discretisation=check)
    model_path = out / "model.toml"
    save_model(fitted, model_path)
    files = [str(model_path), *files]
    thrust, thrust_pred = _thrust_part(data, res, use)
    if figures:
        files += _figures(data, res, names, model, opts, out, fits, thrust, thrust_pred)
    summary = fit_summary(res, thrust, str(model_path), posterior=post, discretisation=check)
    summary.update(_series_part(res, fits))
    summary["files"] = files
    write_json_atomic(out / "fit.json", summary)
    return FeatherCalibration(data, res, check, post, fitted, summary, files)


def _thrust_part(items, res: FitResult, use) -> tuple[list, Any]:
    """The thrust measurements and their fitted predictions (the first block of the vector)."""
    from featherstar.calibrate.data import Measurement

    thrust = [m for m in items if isinstance(m, Measurement)] if "thrust" in use else []
    return thrust, res.predicted[: len(thrust)]


def _figures(items, res: FitResult, names, model, opts, out: Path, fits, thrust, thrust_pred) -> list[str]:
    """The fit's figures: measured vs fitted thrust, rig profiles, shapes overlaid, tip angle over a cycle."""
    from featherstar.calibrate.data import Measurement
    from featherstar.calibrate.figures import grouped_bars, profiles
    from featherstar.calibrate.predict import last_cycles
    from featherstar.calibrate.shape.figures import shapes_overlaid, tip_angle_cycle

    files: list[str] = []
    if thrust:
        files.append(str(grouped_bars(thrust, thrust_pred, out / "fit_bars.png", "measured vs fitted thrust")))
    rig = [m for m in items if isinstance(m, Measurement) and m.profile_N is not None]
    if rig:
        prof = profiles(rig, last_cycles(rig, names, res.best, model, opts, res.elements), out / "fit_profiles.png")
        if prof:
            files.append(str(prof))
    if any(f.kind == "shape" for f in fits):
        files.append(str(shapes_overlaid(fits, out / "fit_shapes.png")))
    if fits:
        files.append(str(tip_angle_cycle(fits, out / "fit_tip_angle.png")))
    return files


def _series_part(res: FitResult, fits) -> dict[str, Any]:
    """``blocks`` (per block n, cost, rms, rms_error, unit), ``use`` and ``series`` (per shape series
    its block, stroke start and whether it was fitted)."""
    return {"use": list(res.use), "blocks": res.block_summary(),
            "series": [{"source": f.series.source, "label": f.series.label, "block": f.kind,
                        "stroke_start_s": f.offset_s, "stroke_start_fitted": f.fitted_offset,
                        "period_s": f.period_s, "frames": int(f.series.time_s.size)} for f in fits]}


__all__ = ["DEFAULT_USE", "DataSelection", "FeatherCalibration", "calibrate_feather", "load_selection", "options_for"]
