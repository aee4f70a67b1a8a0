"""``featherstar feather thrust | curve | modes | sag | animate``: the single-feather model from the shell."""

from __future__ import annotations

import argparse
import logging
import math
import sys
from typing import TYPE_CHECKING

from featherstar import constants
from featherstar.design.quantities import QUANTITIES
from featherstar.feather.params import FeatherParams
from featherstar.feather.choices import DEFAULT_INTEGRATOR, INTEGRATOR_CHOICES
from featherstar.model.arguments import add_model_file_argument, model_from_args
from featherstar.hydro.medium import MEDIA, medium_by_name
from featherstar.stroke.servo import ServoModel
from featherstar.stroke.shapes import SHAPES
from featherstar.cli_types import (add_max_steps, input_file, int_at_least, output_dir, output_file, quantity)

if TYPE_CHECKING:
    from featherstar.feather.simulate import SimulationOptions
    from featherstar.stroke import Stroke

# numpy, the kernels and xarray are imported by the commands that use them, so that
# `featherstar --help` answers at once.

log = logging.getLogger(__name__)


def _add_feather_flags(p: argparse.ArgumentParser, media=tuple(MEDIA)) -> None:
    p.add_argument("--width-mm", type=quantity("width_mm"), required=True, help="feather width w [mm]")
    p.add_argument("--length-mm", type=quantity("length_mm"), required=True, help="feather length l [mm]")
    p.add_argument("--thickness-mm", type=quantity("thickness_mm"), default=QUANTITIES["thickness_mm"].default,
                   help=f"sheet thickness [mm] (default {QUANTITIES['thickness_mm'].default:g})")
    p.add_argument("--modulus-gpa", type=quantity("modulus_gpa"),
                   help=f"Young's modulus E [GPa] (default {QUANTITIES['modulus_gpa'].default:g}, polypropylene)")
    p.add_argument("--youngs-modulus", type=quantity("youngs_modulus_pa"), metavar="PA",
                   help="deprecated alias of --modulus-gpa, in Pa")
    p.add_argument("--density", type=quantity("density_kg_m3"), default=QUANTITIES["density_kg_m3"].default,
                   help=f"feather density [kg/m^3] (default {QUANTITIES['density_kg_m3'].default:g}, polypropylene)")
    p.add_argument("--elements", type=quantity("elements"), default=10, help="rigid elements N >= 2 (default 10)")
    p.add_argument("--medium", choices=media, default="water", help="surrounding fluid (default water)")
    p.add_argument("--fluid-density", type=quantity("fluid_density_kg_m3"),
                   help="override the medium's density [kg/m^3]")
    p.add_argument("--no-added-mass", action="store_true", help="leave out the fluid's added mass")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    add_model_file_argument(p)


def _feather(args, model) -> FeatherParams:
    """The flags' feather; ``model`` (the --model-file's Model, or None): its values replace the flags'."""
    feather = FeatherParams.from_mm(args.width_mm, args.length_mm, args.thickness_mm,
                                    youngs_modulus=_youngs_modulus(args), density=args.density,
                                    elements=args.elements, damping_time=getattr(args, "damping_time", 0.0))
    return model.apply_feather(feather) if model else feather


def _youngs_modulus(args) -> float:
    """E [Pa] from --modulus-gpa [GPa], or from the deprecated --youngs-modulus [Pa] with a warning."""
    if args.youngs_modulus is None:
        modulus = QUANTITIES["modulus_gpa"]
        return modulus.si(modulus.default if args.modulus_gpa is None else args.modulus_gpa)
    if args.modulus_gpa is not None:
        raise ValueError("give either --modulus-gpa or the deprecated --youngs-modulus, not both")
    gpa = args.youngs_modulus / QUANTITIES["modulus_gpa"].to_si
    log.warning("--youngs-modulus [Pa] is deprecated; use --modulus-gpa %g", gpa)
    QUANTITIES["modulus_gpa"].range.check(gpa, "--youngs-modulus (in GPa)")
    return args.youngs_modulus


def _medium(args):
    medium = medium_by_name(args.medium)
    if args.fluid_density is not None:
        medium = medium.with_density(args.fluid_density)
    return medium


def _drag(args, model):
    from featherstar.hydro.drag import ConstantDrag, FlatPlateDrag, TableDrag

    if args.drag_table and (args.cn is not None or args.ct is not None):
        raise ValueError("give either --drag-table or --cn/--ct, not both")
    if args.drag_table:
        nu = _medium(args).kinematic_viscosity or constants.WATER_KINEMATIC_VISCOSITY
        return TableDrag.from_csv(args.drag_table, nu)
    if args.cn is not None or args.ct is not None:
        return ConstantDrag(cn=2.0 if args.cn is None else args.cn, ct=0.0 if args.ct is None else args.ct)
    if model is not None and model.drag is not None:  # --model-file's drag law (the flags above win)
        return model.drag
    return FlatPlateDrag()


def _stroke(args) -> Stroke:
    from featherstar.stroke import Stroke

    return Stroke.from_deg(args.rise, args.fall, args.hold, args.amplitude_deg, args.shape)


def _cycles(text: str):
    """``--cycles``: a whole number >= 1, or ``auto`` (run until the remaining drift is under
    ``--periodic-tolerance``; ``featherstar.feather.periodic``)."""
    if text.strip().lower() == "auto":
        return "auto"
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number of stroke periods or 'auto', got {text!r}") from None
    return quantity("cycles")(str(value))


def _options(args, model) -> SimulationOptions:
    from featherstar.feather.simulate import SimulationOptions

    servo = ServoModel(math.radians(60.0) / args.servo_s_per_60deg, args.servo_stall_torque) if args.servo else None
    cycles = 10 if args.cycles == "auto" else args.cycles   # auto starts from the source's 10
    return SimulationOptions(medium=_medium(args), drag=_drag(args, model), cycles=cycles, servo=servo,
                             added_mass=not args.no_added_mass, integrator=args.integrator,
                             inflow=getattr(args, "inflow_m_s", 0.0))


def _design(args) -> tuple[FeatherParams, Stroke, SimulationOptions]:
    """The command's design, built once: the model file read once, its values applied once."""
    model = model_from_args(args)
    return _feather(args, model), _stroke(args), _options(args, model)


def _run(args):
    """Simulate the command's design, with ``--cycles auto`` until the remaining drift is small."""
    from featherstar.feather.simulate import simulate
    from featherstar.work import check_work, feather_steps

    feather, stroke, opts = _design(args)
    # The work estimate before anything runs (--max-steps); auto counts its most cycles.
    check_work(feather_steps(feather, stroke, opts) * (args.max_cycles / opts.cycles if args.cycles == "auto" else 1.0),
               args.max_steps, "this feather run")
    if args.cycles == "auto":
        from featherstar.feather.until_periodic import simulate_until_periodic

        return simulate_until_periodic(feather, stroke, opts, tolerance=args.periodic_tolerance,
                                       max_cycles=args.max_cycles)
    return simulate(feather, stroke, opts)


def thrust_summary(ds) -> dict:
    """The JSON-ready summary of one simulated design (SI, units in the keys)."""
    import numpy as np

    return {
        "mean_thrust_N": float(ds.mean_thrust),
        "cycle_mean_thrust_N": [float(v) for v in ds.cycle_mean_thrust.values],
        "remaining_drift": float(ds.remaining_drift),
        "periodic": bool(ds.periodic),
        "cycles": int(ds.attrs["cycles"]),
        "peak_force_N": float(ds.peak_force),
        "peak_thrust_N": float(ds.peak_thrust),
        "mean_servo_power_W": float(ds.mean_servo_power),
        "max_root_angle_deg": float(np.degrees(ds.root_angle.max())),
        "period_s": float(ds.period),
        "time_step_s": float(ds.time_step),
        "integrator": str(ds.integrator.values) if "integrator" in ds else "rk4",
        "inflow_m_s": float(ds.inflow) if "inflow" in ds.coords else 0.0,
        "mean_power_W": float(ds.mean_servo_power),
        "efficiency": _finite_or_none(ds.efficiency) if "efficiency" in ds else None,
    }


def _finite_or_none(value) -> float | None:
    v = float(value)
    return v if math.isfinite(v) else None


def _thrust(args) -> int:
    ds = _run(args)
    summary = thrust_summary(ds)
    if args.out:
        from featherstar.feather.simulate import MODEL_VERSION
        from featherstar.netcdf import write_netcdf

        write_netcdf(ds, args.out, history=args.command_line, model_version=MODEL_VERSION)
    if args.json:
        from featherstar.output import print_json

        print_json(summary)
    else:
        print(f"mean thrust (last cycle): {summary['mean_thrust_N'] * 1e3:.3f} mN "
              f"(remaining drift {100 * summary['remaining_drift']:.2f} %, {summary['cycles']} cycles)")
        print("cycle means [mN]: " + " ".join(f"{v * 1e3:.3f}" for v in summary["cycle_mean_thrust_N"]))
        if summary["inflow_m_s"] != 0.0:
            eff = summary["efficiency"]
            print(f"in a stream of {summary['inflow_m_s'] * 1e3:g} mm/s: actuator power "
                  f"{summary['mean_power_W'] * 1e3:.3f} mW, efficiency T U / P "
                  f"{'n/a' if eff is None else f'{eff:.4f}'}")
        if not summary["periodic"]:
            print(f"warning: not yet periodic (estimated remaining drift {100 * summary['remaining_drift']:.2f} % "
                  f"> 0.5 %); run more --cycles or --cycles auto", file=sys.stderr)
    return 0


def _modes(args) -> int:
    from featherstar.feather.modes import natural_frequencies

    freqs = natural_frequencies(_feather(args, model_from_args(args)), _medium(args), added_mass=not args.no_added_mass)
    count = min(args.count, len(freqs))
    if args.json:
        from featherstar.output import print_json

        print_json({"frequencies_Hz": [float(f) for f in freqs[:count]], "medium": args.medium})
    else:
        for i, f in enumerate(freqs[:count], 1):
            print(f"mode {i}: {f:.4f} Hz")
    return 0


def _sag(args) -> int:
    from featherstar.feather.statics import static_equilibrium

    shape = static_equilibrium(_feather(args, model_from_args(args)), _medium(args))
    if args.json:
        from featherstar.output import print_json

        print_json({"tip_deflection_m": shape.tip_deflection, "medium": args.medium,
                    "tip_position_m": shape.nodes[-1].tolist()})
    else:
        print(f"tip deflection (down positive): {shape.tip_deflection * 1e3:.4f} mm")
    return 0


def _animate(args) -> int:
    from featherstar.feather.figures import animate_stroke, check_animation_path

    check_animation_path(args.out)
    ds = _run(args)
    from featherstar.progress import ProgressBar

    with ProgressBar("animate", "frame", args.quiet) as bar:
        path = animate_stroke(ds, args.out, fps=args.fps, progress=bar)
    print(f"animation written to {path}", file=sys.stderr)
    return 0


def _add_stroke_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--rise", type=quantity("rise_s"), required=True, help="power-stroke time 0 -> A [s]")
    p.add_argument("--fall", type=quantity("fall_s"), required=True, help="return-stroke time A -> 0 [s]")
    p.add_argument("--hold", type=quantity("hold_s"), required=True, help="hold after each stroke [s]")
    p.add_argument("--amplitude-deg", type=quantity("amplitude_deg"), default=constants.MAX_STROKE_AMPLITUDE_DEG,
                   help="stroke amplitude [deg] (default 40, the mechanism's maximum)")
    p.add_argument("--shape", choices=tuple(SHAPES), default="cosine", help="ramp shape (default cosine)")
    p.add_argument("--cycles", type=_cycles, default=10,
                   help="stroke periods to simulate (default 10, the source's), or 'auto': until the "
                        "estimated remaining drift of the cycle means is under --periodic-tolerance")
    p.add_argument("--periodic-tolerance", type=quantity("periodic_tolerance"), default=0.005,
                   help="with --cycles auto: remaining drift to reach (relative, default 0.005 = 0.5 %%)")
    p.add_argument("--max-cycles", type=quantity("cycles"), default=80,
                   help="with --cycles auto: at most this many (default 80)")
    p.add_argument("--cn", type=quantity("drag_coefficient"),
                   help="constant normal drag coefficient (with --ct; default model: flat plate)")
    p.add_argument("--ct", type=quantity("drag_coefficient"), help="constant longitudinal drag coefficient")
    p.add_argument("--drag-table", type=input_file, metavar="CSV", help="drag table: columns re|velocity_m_s, cn[, ct]")
    p.add_argument("--damping-time", type=quantity("damping_time_s"), default=0.0,
                   help="structural damping time [s] (default 0)")
    p.add_argument("--integrator", choices=INTEGRATOR_CHOICES, default=DEFAULT_INTEGRATOR,
                   help=f"time stepping: rosw (linearly implicit Rosenbrock-W, step set by accuracy), rk4 "
                        f"(step set by the chain's stiffest mode) or auto, the cheaper per design "
                        f"(default {DEFAULT_INTEGRATOR})")
    p.add_argument("--servo", action="store_true", help="put the servo model between command and root")
    p.add_argument("--servo-s-per-60deg", type=quantity("servo_s_per_60deg"), default=0.17,
                   help="servo no-load speed [s per 60 deg]")
    p.add_argument("--servo-stall-torque", type=quantity("servo_stall_torque_N_m"), default=ServoModel().stall_torque,
                   help="servo stall torque [N m]")
    add_max_steps(p)


def _add_inflow_flag(p: argparse.ArgumentParser) -> None:
    p.add_argument("--inflow-m-s", type=quantity("inflow_m_s"), default=0.0, metavar="U",
                   help="speed [m/s] of a stream along the thrust axis, against the thrust, as the robot's "
                        "forward motion makes it (default 0: still water; negative: moving backwards)")


def _speeds(text: str) -> tuple[float, ...]:
    """``--inflow-m-s START:STOP:COUNT`` of ``feather curve``: the speeds, each in the quantity's range."""
    from featherstar.design.quantities import RANGES
    from featherstar.feather.curve import speed_range

    try:
        speeds = speed_range(text)
        for u in (speeds[0], speeds[-1]):
            RANGES["inflow_m_s"].check(u)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return speeds


def _curve(args) -> int:
    from pathlib import Path

    from featherstar.feather.curve import plot_curve, thrust_speed_curve
    from featherstar.feather.simulate import MODEL_VERSION
    from featherstar.netcdf import write_netcdf
    from featherstar.work import check_work, feather_steps

    if args.cycles == "auto":
        raise ValueError("feather curve takes a whole --cycles (every speed runs as long), not 'auto'")
    feather, stroke, opts = _design(args)
    speeds = args.speeds
    check_work(feather_steps(feather, stroke, opts) * len(speeds), args.max_steps,
               f"this curve of {len(speeds)} speeds")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    curve = thrust_speed_curve(feather, stroke, opts, speeds)
    data = write_netcdf(curve, out / "curve.nc", history=args.command_line, model_version=MODEL_VERSION)
    figure = plot_curve(curve, out / "curve.png")
    zero = curve.attrs["zero_thrust_speed_m_s"]
    summary = {
        "inflow_m_s": curve.inflow.values.tolist(),
        "mean_thrust_N": curve.mean_thrust.values.tolist(),
        "mean_power_W": curve.mean_power.values.tolist(),
        "efficiency": [_finite_or_none(v) for v in curve.efficiency.values],
        "periodic": [bool(v) for v in curve.periodic.values],
        "zero_thrust_speed_m_s": zero if math.isfinite(zero) else None,
        "files": [str(data), str(figure)],
    }
    if args.json:
        from featherstar.output import print_json

        print_json(summary)
        return 0
    for u, t, pw in zip(summary["inflow_m_s"], summary["mean_thrust_N"], summary["mean_power_W"]):
        print(f"U {u * 1e3:8.2f} mm/s: thrust {t * 1e3:8.3f} mN, power {pw * 1e3:7.3f} mW")
    print("zero thrust at " + (f"{zero * 1e3:.2f} mm/s" if math.isfinite(zero) else "no speed of the curve"))
    print(f"written: {data}, {figure}")
    if not all(summary["periodic"]):
        print("warning: some speeds are not yet periodic; run more --cycles", file=sys.stderr)
    return 0


def register(subparsers) -> None:
    feather = subparsers.add_parser("feather", help="simulate one flexible feather")
    sub = feather.add_subparsers(dest="feather_command", metavar="SUBCOMMAND", required=True)

    p = sub.add_parser("thrust", help="flap a feather and report its thrust")
    _add_feather_flags(p)
    _add_stroke_flags(p)
    _add_inflow_flag(p)
    p.add_argument("--out", type=output_file(".nc"), metavar="FILE.nc", help="also save the whole time series (netCDF)")
    p.set_defaults(func=_thrust)

    p = sub.add_parser("curve", help="the thrust-speed curve: mean thrust, power and efficiency against a stream",
                       description="Flap the feather in streams of speeds START..STOP against its thrust (one "
                                   "batch) and write DIR/curve.nc, DIR/curve.png and the speed of zero thrust.")
    _add_feather_flags(p)
    _add_stroke_flags(p)
    p.add_argument("--inflow-m-s", type=_speeds, required=True, metavar="START:STOP:COUNT", dest="speeds",
                   help="COUNT stream speeds [m/s] from START to STOP, both included (e.g. 0:0.03:21; a "
                        "negative START as --inflow-m-s=-0.01:0.03:21)")
    p.add_argument("--out", type=output_dir, required=True, metavar="DIR", help="output folder")
    p.set_defaults(func=_curve)

    p = sub.add_parser("modes", help="natural frequencies of the clamped feather (drag off)")
    _add_feather_flags(p)
    p.add_argument("--count", type=int_at_least(1, 1000), default=5, help="how many modes to print (default 5)")
    p.set_defaults(func=_modes)

    p = sub.add_parser("sag", help="static tip deflection under gravity and buoyancy")
    _add_feather_flags(p)
    p.set_defaults(func=_sag)

    p = sub.add_parser("animate", help="animate the feather bending through a stroke (GIF or MP4)")
    _add_feather_flags(p)
    _add_stroke_flags(p)
    p.add_argument("--out", type=output_file(".gif", ".mp4", ".png"), required=True,
                   help="output file (.gif; .mp4 with ffmpeg; .png for a strip of frames)")
    _add_inflow_flag(p)
    p.add_argument("--fps", type=quantity("fps"), default=25, help="frames per second of the animation")
    p.set_defaults(func=_animate)
