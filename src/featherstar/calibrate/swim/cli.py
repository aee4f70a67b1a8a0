"""``featherstar calibrate swim``: fit the body's drag (and optionally added mass) to tracked swims.

    featherstar calibrate swim --data FILE [FILE...] --fit axial_drag[,axial_added_mass,...] \\
        --configuration 111111,111111 --controller 0.1,0.5,0 --out DIR [--json]

Everything (data files, configurations, controllers, --fit names, the model file, the output
folder) is checked before the first swim; outputs are written atomically at the end; the swims
stay in DIR/swim_evaluations/ so a rerun (or an interrupted fit) simulates only what is missing.
A fit that stops on --max-evaluations without converging writes its outputs marked ``converged``
false and exits 5 (``featherstar.calibrate.convergence_cli.EXIT_CODES``). See docs/calibrate.md, "calibrate swim".
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

from featherstar.calibrate.convergence_cli import add_max_evaluations, not_converged_exit, print_not_converged
from featherstar.cli_types import numbers, input_file, nonempty_str, output_dir
from featherstar.cli_types import quantity
from featherstar.swim.choices import FEATHER_DRAG, FEATHERS
from featherstar.model.arguments import add_model_file_argument, model_from_args

log = logging.getLogger(__name__)

CACHE_DIR = "swim_evaluations"


def _calibrate_swim(args) -> int:
    import dataclasses

    from featherstar.calibrate.swim.data import load_trajectories
    from featherstar.calibrate.swim.fit import (
        SwimFitOptions,
        fit_swim,
        fitted_swim_model,
        parse_swim_fit,
        swim_fit_summary,
    )
    from featherstar.io import write_json_atomic
    from featherstar.model import save_model
    from featherstar.model.arguments import model_record
    from featherstar.output import print_json
    from featherstar.robot.description import load_robot

    names = parse_swim_fit(args.fit)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {args.out!r} is a file, not a folder")
    model = model_from_args(args)
    robot = load_robot(args.robot)
    if model is not None:  # its [body] is the start, its feather values and drag law the thrust's
        robot = dataclasses.replace(robot, body=model.apply_body(robot.body))
    initial = None
    if args.initial:
        from featherstar.calibrate.swim.parameters import SWIM_PARAMETERS
        from featherstar.cli_types import start_values

        initial = start_values(args.initial, "--initial", {n: (SWIM_PARAMETERS[n].low, SWIM_PARAMETERS[n].high)
                                                            for n in names})
    centre = None
    if args.buoyancy_centre:
        bx, by, bz = numbers(args.buoyancy_centre, "--buoyancy-centre", 3, within="robot_offset_m")
        centre = (bx, by, bz)
    opts = SwimFitOptions(mode=args.mode, start=args.start, thrust=args.thrust, servo=args.servo,
                          buoyancy_centre=centre, feather_drag=args.feather_drag, feathers=args.feathers, dt=args.dt,
                          time_origin=args.time_origin, max_offset_s=args.max_offset, align=args.align)
    trajs = load_trajectories(args.data, configurations=args.configuration, controllers=args.controller,
                              plane=args.plane,
                              position_sigma=args.position_sigma_mm * 1e-3 if args.position_sigma_mm else None,
                              heading_sigma=math.radians(args.heading_sigma_deg) if args.heading_sigma_deg else None)
    if opts.align == "rotation" and not any(t.observed[0] and t.observed[1] for t in trajs):
        raise ValueError("--align rotation needs x and y observed (a top view); no data file has both")
    log.info("calibrate swim: fitting %s to %d trajectories", ", ".join(names), len(trajs))
    res = fit_swim(trajs, names, robot, model=model, options=opts, start=initial, scan=not args.no_scan,
                   cache=out / CACHE_DIR, max_nfev=args.max_evaluations, progress=log.info)
    model_path = out / "model.toml"
    base_body = robot.body
    save_model(fitted_swim_model(res, args.data, base_body, model,
                                 note=f"featherstar calibrate swim --fit {','.join(names)}"), model_path)
    files = [str(model_path)]
    if not args.no_figures:
        from featherstar.calibrate.swim.figures import speed_figure, trajectories_figure

        files.append(str(trajectories_figure(trajs, res.alignments, out / "fit_trajectories.png")))
        files.append(str(speed_figure(trajs, res.alignments, out / "fit_speed.png")))
    summary = swim_fit_summary(res, trajs, str(model_path), opts)
    summary["base_model_file"] = model_record(model)
    summary["files"] = files
    write_json_atomic(out / "fit.json", summary)
    if summary["at_bounds"]:
        log.warning("calibrate swim: %s at a bound of its range (0.05-20 x the base body): the data want a value "
                    "outside it; check what is held fixed (the feather model's thrust and drag)",
                    ", ".join(summary["at_bounds"]))
    if args.json:
        print_json(summary)
        return not_converged_exit(summary, out / CACHE_DIR, "--initial")
    from featherstar.calibrate.result import print_fitted

    print_fitted(summary, names, res.unidentifiable_reason, " (x the base body's values)")
    for t in summary["trajectories"]:
        off = f", start offset {t['start_offset_s']:.3f} s" if t["start_offset_s"] is not None else ""
        print(f"  {t['label']}: rms position error {1e3 * t['rms_position_error_m']:.2f} mm{off}")
    print(f"cost {res.cost:.4g}, reduced chi-square {res.reduced_chi_square:.3g}, converged {res.converged}, "
          f"{res.simulations} swims; model file {model_path}")
    print_not_converged(summary)
    return not_converged_exit(summary, out / CACHE_DIR, "--initial")


def add_swim_parser(sub) -> None:
    """Add ``calibrate swim`` to the ``calibrate`` subparsers ``sub``."""
    from featherstar.calibrate.swim.parameters import ALIGNS, PLANES, SWIM_PARAMETERS, TIME_ORIGINS

    p = sub.add_parser("swim", help="fit the body's drag (and added mass) to tracked swim trajectories, "
                                    "the feather model held fixed")
    p.add_argument("--data", nargs="+", type=input_file, required=True, metavar="FILE",
                   help="track.nc of `featherstar track swim`, a netCDF with position or x, y[, z], or CSV "
                        "(time_s, x_m, y_m, z_m[, heading_rad]; a missing column is an unobserved axis)")
    p.add_argument("--fit", type=nonempty_str, required=True, metavar="NAMES",
                   help=f"comma-separated scales on the body's values: {', '.join(SWIM_PARAMETERS)}")
    p.add_argument("--configuration", nargs="+", type=nonempty_str, metavar="CONFIG",
                   help="attached feathers (111111,011111): one for all files or one per file (default: the "
                        "file's 'configuration' attribute)")
    p.add_argument("--controller", nargs="+", type=nonempty_str, metavar="RISE,FALL,HOLD",
                   help="every layer's stroke [s]: one for all files or one per file (default: the file's "
                        "'controller' attribute)")
    p.add_argument("--out", type=output_dir, required=True, metavar="DIR", help="output folder")
    p.add_argument("--robot", type=nonempty_str, default="paper", help="robot TOML file or preset (default: paper)")
    p.add_argument("--mode", choices=("free", "rod"), default="free", help="free swimming or along a rod")
    p.add_argument("--start", choices=("horizontal", "down", "up"),
                   help="the swims' start attitude (default: horizontal free, down on the rod)")
    p.add_argument("--thrust", choices=("mean", "resolved"), default="mean",
                   help="stroke-mean thrust or the time-resolved root force (default mean)")
    p.add_argument("--servo", action="store_true", help="feathers driven through the servo model")
    p.add_argument("--buoyancy-centre", type=nonempty_str, help="override the centre of buoyancy X,Y,Z [m]")
    p.add_argument("--feather-drag", choices=FEATHER_DRAG, default="quasi-steady",
                   help="how the feathers meet the body's motion, as in `featherstar swim` (default quasi-steady)")
    p.add_argument("--feathers", choices=FEATHERS, default="tables",
                   help="the feathers, as in `featherstar swim`: tables (default) or flexible (chains riding the "
                        "body; --mode rod only): the body's drag is then fitted under the coupled model")
    p.add_argument("--dt", type=quantity("dt_s"), help="swim time step [s]")
    p.add_argument("--plane", choices=tuple(PLANES), default="xy",
                   help="plane of a two-coordinate track.nc: xy top view (default), xz side view")
    p.add_argument("--time-origin", choices=TIME_ORIGINS, default="fit",
                   help="fit each file's start offset (default) or take file time as swim time (known)")
    p.add_argument("--max-offset", type=quantity("max_offset_s"), default=5.0, metavar="S",
                   help="latest swim time of a file's first sample [s] (default 5)")
    p.add_argument("--align", choices=ALIGNS, default="translation",
                   help="remove the camera's origin (default) or also its rotation about the vertical")
    p.add_argument("--position-sigma-mm", type=quantity("position_sigma_mm"), metavar="MM",
                   help="position noise [mm] (default: estimated per file and axis from the data)")
    p.add_argument("--heading-sigma-deg", type=quantity("angle_sigma_deg"), metavar="DEG",
                   help="heading noise [deg] (default: estimated from the data)")
    p.add_argument("--initial", type=nonempty_str, metavar="V1,V2,...", help="start scales instead of the scan")
    p.add_argument("--no-scan", action="store_true", help="start from the base body (scales 1) without the scan")
    add_max_evaluations(p)
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--no-figures", action="store_true", help="write no figures")
    add_model_file_argument(p)
    p.set_defaults(func=_calibrate_swim)

