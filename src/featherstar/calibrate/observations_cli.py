"""``calibrate feather``'s observation flags (``--use``, ``--shape-design``, ``--shape-sigma-m``,
``--tip-angle-sigma-deg``), the loading of every data kind, and the shape and profile parts of
its figures and summary (kept here so that ``calibrate/cli.py`` only calls them)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from featherstar.cli_types import nonempty_str, positive_float

DATA_HELP = ("files of any of these kinds, recognised by content: rig netCDF (featherstar rig measure); CSV of mean "
             "thrust per design (width_mm,length_mm,rise_s,fall_s,hold_s,thrust_N,thrust_std_N,repeats); "
             "shape.nc (featherstar track feather); CSV of shapes (time_s, s_m or node, x_m, z_m[, sigma_m]); "
             "CSV of tip angles (time_s, tip_angle_rad[, tip_angle_sigma_rad])")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--use", type=nonempty_str, metavar="BLOCKS",
                   help="comma-separated observation blocks to fit: thrust, profile, shape, tip_angle "
                        "(default thrust,shape,tip_angle: every block the data hold but the rig's phase profile)")
    p.add_argument("--shape-design", type=nonempty_str, metavar="W_MM,L_MM,RISE_S,FALL_S,HOLD_S[,AMP_DEG]",
                   help="the design and stroke of shape / tip-angle files that record none")
    p.add_argument("--shape-sigma-m", type=positive_float, metavar="M",
                   help="standard error of every shape coordinate [m] (replaces the file's or the tracker's)")
    p.add_argument("--tip-angle-sigma-deg", type=positive_float, metavar="DEG",
                   help="standard error of every tip angle [deg] (replaces the file's or the tracker's)")


def load(args) -> tuple[list, tuple[str, ...]]:
    """The items of ``--data`` and the blocks of ``--use``, checked (ValueError naming the value)."""
    from featherstar.calibrate.observations import check_use, parse_use
    from featherstar.calibrate.readers import load_observations
    from featherstar.calibrate.shape.data import parse_design

    use = parse_use(getattr(args, "use", None))
    design = parse_design(args.shape_design) if getattr(args, "shape_design", None) else None
    tip = getattr(args, "tip_angle_sigma_deg", None)
    items = load_observations(args.data, design, getattr(args, "shape_sigma_m", None),
                              math.radians(tip) if tip is not None else None)
    check_use(items, use)
    return items, use


#: Output samples per cycle when the profile is fitted: the thrust of a 0.1 s rise peaks at ~50x its
#: mean, and the profile interpolated from 100 samples per cycle misses the truth's (simulated at
#: 400) by ~10x its noise's standard error (weighted RMS 7-9 against 0.8 at 400, measured on
#: tests/calibrate/profile_truth.py).
PROFILE_SAMPLES_PER_CYCLE = 400


def options_for(use, opts):
    """``opts`` with PROFILE_SAMPLES_PER_CYCLE output samples per cycle when the profile is fitted."""
    import dataclasses

    if "profile" in use and opts.samples_per_cycle < PROFILE_SAMPLES_PER_CYCLE:
        return dataclasses.replace(opts, samples_per_cycle=PROFILE_SAMPLES_PER_CYCLE)
    return opts


def thrust_part(items, res, use) -> tuple[list, Any]:
    """The thrust measurements and their fitted predictions (the first block of the vector)."""
    from featherstar.calibrate.data import Measurement

    thrust = [m for m in items if isinstance(m, Measurement)] if "thrust" in use else []
    return thrust, res.predicted[: len(thrust)]


def figures(items, res, names, model, opts, out: Path, fits) -> list[str]:
    """The fit's figures beyond the bars: rig profiles, shapes overlaid, tip angle over a cycle."""
    from featherstar.calibrate.data import Measurement
    from featherstar.calibrate.figures import profiles
    from featherstar.calibrate.shape.figures import shapes_overlaid, tip_angle_cycle
    from featherstar.calibrate.predict import last_cycles

    files: list[str] = []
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


def summary_part(res, fits) -> dict[str, Any]:
    """``blocks`` (per block n, cost, rms, rms_error, unit), ``use`` and ``series`` (per shape series
    its block, stroke start and whether it was fitted)."""
    return {"use": list(res.use), "blocks": res.block_summary(),
            "series": [{"source": f.series.source, "label": f.series.label, "block": f.kind,
                        "stroke_start_s": f.offset_s, "stroke_start_fitted": f.fitted_offset,
                        "period_s": f.period_s, "frames": int(f.series.time_s.size)} for f in fits]}
