"""``featherstar swim`` and ``featherstar plan``: simulate the robot swimming; plan detachments."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from featherstar.cli_types import (numbers, add_max_steps, input_file, int_at_least, nonempty_str,
                                   nonnegative_int, output_dir, quantity)
from featherstar.swim.choices import FEATHER_DRAG, FEATHERS
from featherstar.model.arguments import add_model_file_argument, model_from_args, model_record
from featherstar.output import print_json


def _layers(text: str) -> tuple[int, ...]:
    """``"1,2"`` -> layer numbers (1-based); the robot checks that they exist."""
    try:
        layers = tuple(int(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"--layers-on needs comma-separated layer numbers, got {text!r}") from None
    if len(set(layers)) != len(layers):
        raise ValueError(f"--layers-on names a layer twice, got {text!r}")
    return layers


def _setup(args):
    from featherstar.robot.configuration import Configuration
    from featherstar.robot.description import load_robot
    from featherstar.swim.events import load_events, parse_detach, parse_layer_switch
    from featherstar.swim.simulate import SwimOptions

    robot = load_robot(args.robot)
    model = model_from_args(args)  # --model-file: the thrust's feather model, the feathers' drag, the body
    if model is not None:
        robot = dataclasses.replace(robot, body=model.apply_body(robot.body))
    config = Configuration.parse(robot, args.attached) if args.attached is not None else Configuration.full(robot)
    events = [parse_detach(t) for t in (getattr(args, "detach", None) or [])]
    events += [parse_layer_switch(t, False) for t in (getattr(args, "layer_off", None) or [])]
    events += [parse_layer_switch(t, True) for t in (getattr(args, "layer_on", None) or [])]
    if getattr(args, "events", None):
        events += load_events(args.events)
    opts = SwimOptions(
        duration=args.duration, mode=args.mode, thrust=args.thrust or "mean", thrust_source=args.thrust_source,
        servo=args.servo, layers_on=_layers(args.layers_on) if args.layers_on else None,
        start=args.start, tank=numbers(args.tank, "--tank", 3, within="tank_m") if args.tank else None, dt=args.dt,
        buoyancy_centre=(numbers(args.buoyancy_centre, "--buoyancy-centre", 3, within="robot_offset_m")
                         if args.buoyancy_centre else None),
        radial_force=args.radial_force, feather_drag=args.feather_drag or "quasi-steady",
        feathers=args.feathers or default_feathers(args, events), elements=args.elements, model=model,
        feather_drag_scale=model.value("drag_scale", 1.0) if model is not None else 1.0)
    _check_work(args, config, opts)
    return config, opts, events


def default_feathers(args, events) -> str:
    """The feather model when ``--feathers`` is not given: ``flexible`` (the coupled model) for
    ``swim``, ``tables`` for ``plan`` (its search runs many swims) and for a swim given an option
    only the tables take (``--thrust``, ``--feather-drag``, ``--thrust-source robot``,
    ``--radial-force``) or a layer switch without ``--servo`` (the coupled model switches a layer
    through the servo model only)."""
    if args.command != "swim":
        return "tables"
    tables_only = (args.thrust is not None or args.feather_drag is not None or args.thrust_source == "robot"
                   or args.radial_force)
    switch = any(e.kind != "detach" for e in events) and not args.servo
    return "tables" if tables_only or switch else "flexible"


def _check_work(args, config, opts) -> None:
    """Refuse before it starts a swim (or a plan's swims) estimated above --max-steps."""
    from featherstar.work import check_work

    runs = 1 + getattr(args, "max_detach", 0) * getattr(args, "times", 0) * config.n_attached
    what = "this plan's swims" if runs > 1 else "this swim"
    if opts.feathers == "flexible":
        # the chains' own steps, each costing per feather (free) or per layer (rod) one chain step and
        # the unit responses to the body's acceleration (three free, one on the rod), counted as steps
        from featherstar.feather.layout import P_FALL, P_HOLD, P_NFALL, P_NHOLD, P_NRISE, P_RISE
        from featherstar.swim.flexible import chain_rows

        r = chain_rows(config, opts, 1.0)[0][0]
        dt = (r[P_RISE] + r[P_FALL] + 2 * r[P_HOLD]) / (r[P_NRISE] + r[P_NFALL] + 2 * r[P_NHOLD])
        if opts.dt is not None:
            dt = min(dt, opts.dt)
        per_step = 4 * config.n_attached if opts.mode == "free" else 2 * config.robot.n_layers
        check_work(runs * per_step * opts.duration / dt, args.max_steps, what,
                   f"--duration {opts.duration:g} s on the chains' steps of {dt:.3g} s, {per_step} chain steps each")
        return
    ramp = min(min(layer.stroke.rise, layer.stroke.fall) for layer in config.robot.layers)
    dt = opts.dt or (0.01 if opts.thrust == "mean" else min(0.01, ramp / 25))  # swim.simulate's own rule
    check_work(runs * opts.duration / dt, args.max_steps, what,
               f"--duration {opts.duration:g} s at --dt {dt:g} s" + (f", {runs} swims" if runs > 1 else ""))


def _write(ds, out: Path, animate: bool, goal=None, *, history: str) -> list[str]:
    from featherstar.feather.simulate import MODEL_VERSION
    from featherstar.netcdf import write_netcdf
    from featherstar.swim.figures import animate as make_gif, plot_paths, plot_speed

    out.mkdir(parents=True, exist_ok=True)
    files = []
    files.append(str(write_netcdf(ds, out / "trajectory.nc", history=history, model_version=MODEL_VERSION)))
    files.append(str(plot_paths({ds.attrs["attached_start"]: ds}, out / "paths.png", goal=goal)))
    files.append(str(plot_speed({ds.attrs["attached_start"]: ds}, out / "speed.png")))
    if animate:
        files.append(str(make_gif(ds, out / "animation.gif")))
    return files


def _swim(args) -> int:
    from featherstar.swim.simulate import summary, swim

    if args.animate and not args.out:
        raise ValueError("--animate writes animation.gif into the --out folder; give --out DIR")
    config, opts, events = _setup(args)
    ds = swim(config, opts, events)
    res = summary(ds)
    res["model_file"] = model_record(opts.model)
    if args.out:
        res["files"] = _write(ds, Path(args.out), args.animate, history=args.command_line)
    if args.json:
        print_json(res)
    else:
        p = res["final_position_m"]
        h = res["heading_change_deg"]
        heading = f"{h:.1f} deg" if h is not None else "undefined (vertical travel)"
        print(f"{res['attached_start']} -> {res['attached_end']}: final position ({p[0]:.3f}, {p[1]:.3f}, "
              f"{p[2]:.3f}) m, mean speed {1e3 * res['mean_speed_m_s']:.1f} mm/s, heading change "
              f"{heading}, vertical turn {res['vertical_turn_deg'] or 0.0:.1f} deg, stop: {res['stop_reason']}")
    return 0


def _plan(args) -> int:
    from featherstar.swim.plan import heading_miss, plan, point_miss
    from featherstar.swim.simulate import summary

    if (args.goal is None) == (args.heading is None):
        raise ValueError("plan needs exactly one of --goal X,Y,Z and --heading DEG")
    goal = numbers(args.goal, "--goal", 3, within="goal_m") if args.goal else None   # before any swim
    config, opts, _ = _setup(args)
    miss = point_miss(goal) if goal is not None else heading_miss(args.heading)
    unit = "m" if args.goal else "deg"
    res = plan(config, miss, opts, max_detach=args.max_detach, n_times=args.times, min_gain=args.min_gain)
    s = summary(res.trajectory)
    out = {
        "goal": {"point_m": list(goal)} if goal is not None else {"heading_deg": args.heading},
        "shed_at_start": [list(p) for p in res.shed_at_start],
        "detach": [f"{e.time:g}:{e.layer}:{e.slot}" for e in res.events],
        f"miss_{unit}": res.miss, f"miss_without_detachment_{unit}": res.miss_without,
        "n_simulations": res.n_simulations,
        "min_gain": res.min_gain,
        "declined": ({k: (v if k in ("layer", "slot") else float(v)) for k, v in res.declined.items()}
                     if res.declined else None),
        "path_m": res.trajectory["position"].values[:: max(1, len(res.trajectory.time) // 50)].tolist(),
        **{k: s[k] for k in ("final_position_m", "mean_speed_m_s", "heading_change_deg", "attached_end")},
        "model_file": model_record(opts.model),
    }
    if args.out:
        out["files"] = _write(res.trajectory, Path(args.out), False,
                              goal=goal, history=args.command_line)
    if args.json:
        print_json(out)
    else:
        print(f"shed at start {out['shed_at_start']}, detach {out['detach']}: miss {res.miss:.4g} "
              f"{unit} (without detachment {res.miss_without:.4g})")
    return 0


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--attached", type=nonempty_str,
                   help="configuration, one 0/1 string per layer (default: every slot)")
    p.add_argument("--robot", type=nonempty_str, default="paper", help="robot TOML file or preset (default: paper)")
    p.add_argument("--layers-on", type=nonempty_str, help="layers that flap, e.g. 1,2 (default: all)")
    p.add_argument("--duration", type=quantity("duration_s"), default=25.0, help="run length [s] (default 25)")
    p.add_argument("--thrust", choices=("mean", "resolved"),
                   help="the tables' thrust: stroke-mean (fast) or time-resolved root force (default mean)")
    p.add_argument("--thrust-source", choices=("feather", "robot"), default="feather",
                   help="thrust from the feather simulator (default) or the robot file's thrust_N")
    p.add_argument("--mode", choices=("free", "rod"), default="free", help="free swimming or along a rod")
    p.add_argument("--servo", action="store_true", help="feathers driven through the servo model")
    p.add_argument("--start", choices=("horizontal", "down", "up"), help="initial attitude of the thrust axis")
    p.add_argument("--tank", type=nonempty_str, help="tank size X,Y,Z [m]; stop at a wall (rod mode: at the floor)")
    p.add_argument("--buoyancy-centre", type=nonempty_str,
                   help="override the centre of buoyancy X,Y,Z [m] (e.g. 0,0,0)")
    p.add_argument("--radial-force", action="store_true", help="also apply the feathers' radial root force")
    p.add_argument("--feather-drag", choices=FEATHER_DRAG,
                   help="the tables' model of how the feathers meet the body's motion: quasi-steady (default: "
                        "still-water thrust and face-on drag), flapping (plus the flapping cross term) or stream "
                        "(thrust and drag of the flexible chain in the stream the body's motion makes; tables at 16 "
                        "speeds per design)")
    p.add_argument("--feathers", choices=FEATHERS,
                   help="the feathers: flexible (every feather a flexible chain riding the body, integrated with "
                        "it, free or on the rod: swim's default) or tables (each layer's thrust simulated "
                        "beforehand, the drag by --feather-drag: plan's default, and swim's when an option only the "
                        "tables take is given: --thrust, --feather-drag, --thrust-source robot, --radial-force, or a "
                        "layer switch without --servo)")
    p.add_argument("--elements", type=int_at_least(2, 80, "a chain of more elements resolves nothing a 0.5 mm thick "
                                                        "feather shows"), default=10,
                   help="chain elements of each flexible feather (--feathers flexible; default 10)")
    p.add_argument("--dt", type=quantity("dt_s"), help="time step [s] (flexible: at most this, on the chains' steps)")
    p.add_argument("--out", type=output_dir, help="folder for trajectory.nc and figures")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_model_file_argument(p)
    add_max_steps(p)


def register(subparsers) -> None:
    """Add ``featherstar swim`` and ``featherstar plan``."""
    s = subparsers.add_parser("swim", help="simulate the robot swimming (6-DOF or on a rod)")
    _common(s)
    s.add_argument("--detach", nargs="+", type=nonempty_str, metavar="T:LAYER:SLOT",
                   help="shed slot SLOT of LAYER at T s")
    s.add_argument("--layer-off", nargs="+", type=nonempty_str, metavar="T:LAYER", help="stop a layer at T s")
    s.add_argument("--layer-on", nargs="+", type=nonempty_str, metavar="T:LAYER", help="start a layer at T s")
    s.add_argument("--events", type=input_file,
                   help="TOML file of [[event]] tables (time_s, detach/layer_on/layer_off)")
    s.add_argument("--animate", action="store_true", help="with --out: also write animation.gif")
    s.set_defaults(func=_swim)

    p = subparsers.add_parser("plan", help="plan which feathers to shed, and when, to reach a goal")
    _common(p)
    p.add_argument("--goal", type=nonempty_str, help="goal point X,Y,Z [m]")
    p.add_argument("--heading", type=quantity("heading_deg"),
                   help="goal heading [deg] in the horizontal plane (from +x)")
    p.add_argument("--max-detach", type=nonnegative_int, default=2, help="at most K detachments (default 2)")
    p.add_argument("--times", type=int_at_least(1, 1000, "candidate times beyond a thousand resolve nothing a "
                                                         "0.01 s step can"), default=4,
                   help="candidate detachment times (default 4)")
    p.add_argument("--min-gain", type=quantity("min_gain"), default=0.05,
                   help="shed only when a detachment cuts the miss by at least this fraction of it "
                        "(default 0.05: shedding is irreversible)")
    p.set_defaults(func=_plan)
