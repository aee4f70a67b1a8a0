"""``featherstar robot analyze|detach|show``: configuration analysis and detachment decisions."""

from __future__ import annotations

import argparse
import sys

from featherstar.cli_types import int_at_least, nonempty_str, nonnegative_int, numbers, output_file, quantity
from featherstar.output import print_json


def _load(args):
    from featherstar.robot.configuration import Configuration
    from featherstar.robot.description import load_robot

    robot = load_robot(args.robot)
    if getattr(args, "thrust", None):
        thrusts = numbers(args.thrust, "--thrust", robot.n_layers, "(thrust per layer [N])",
                          within="layer_thrust_N")
        robot = robot.with_layer_thrusts(list(thrusts))
    config = Configuration.parse(robot, args.attached) if args.attached is not None else Configuration.full(robot)
    return robot, config


def _analyze(args) -> int:
    from featherstar.controllability.analysis import analyze

    _, config = _load(args)
    res = analyze(config, args.model, args.horizon).as_dict()
    if args.json:
        print_json(res)
    else:
        w = res["wrench"]
        print(f"robot {res['robot']}, attached {res['attached']}, model {res['model']}, horizon {res['horizon_s']} s")
        print(f"rank {res['rank']} of {res['n_states']} (Kalman rank {res['kalman_rank']})")
        for k in ("T_tot", "tau_pitch", "tau_roll"):
            print(f"  {k:9s} per unit layer thrust: " + ", ".join(f"{v:.4g}" for v in w[k]))
        g = res["gramian"]
        print(f"Gramian: min_eig {g['min_eig']:.4g}, trace {g['trace']:.4g}, logdet {g['logdet']}")
    return 0


def _detach(args) -> int:
    from featherstar.detachment import detach_for_controllability, detach_for_thrust

    if args.objective == "controllability" and (args.weights is not None or args.signed):
        raise ValueError(f"--weights and --signed are eq. 8 options (--objective thrust); got --weights "
                         f"{args.weights!r} with --objective controllability")
    _, config = _load(args)
    if args.objective == "thrust":
        if args.weights is None:
            raise ValueError("--objective thrust needs --weights KT,KROLL,KPITCH")
        weights = numbers(args.weights, "--weights", 3, "KT,KROLL,KPITCH", within="eq8_weight")
        res = detach_for_thrust(config, weights, signed=args.signed, max_shed=args.max_shed,
                                method=args.method, width=args.beam_width)
    else:
        res = detach_for_controllability(config, model=args.model, horizon=args.horizon, measure=args.tie_break,
                                         max_shed=args.max_shed, method=args.method, width=args.beam_width)
    out = res.as_dict()
    if args.json:
        print_json(out)
    else:
        shed = ", ".join(f"layer {a} slot {b}" for a, b in out["shed"]) or "nothing"
        print(f"{out['objective']}: shed {shed}; {out['attached_before']} -> {out['attached_after']}")
        print(f"before {out['before']}\nafter  {out['after']}")
    return 0


def _show(args) -> int:
    from featherstar.robot.drawing import save_top_view, terminal_view

    _, config = _load(args)
    if args.out:
        path = save_top_view(config, args.out)
        print(f"top view written to {path}", file=sys.stderr)
    if args.json:
        from featherstar.robot.wrench import wrench

        print_json({"robot": config.robot.name, "attached": str(config), "n_attached": config.n_attached,
                    "wrench": wrench(config).as_dict(), "picture": args.out, "text": terminal_view(config)})
    else:
        print(terminal_view(config))
    return 0


def _common(p: argparse.ArgumentParser, model: bool = True) -> None:
    p.add_argument("--attached", type=nonempty_str,
                   help="configuration, one 0/1 string per layer, comma-separated, slots in the "
                        "robot's order (e.g. 111111,011111); default: every slot")
    p.add_argument("--robot", type=nonempty_str, default="paper",
                   help="robot TOML file or preset name (default: paper)")
    p.add_argument("--thrust", type=nonempty_str,
                   help="per-feather thrust of each layer [N], comma-separated (default: the robot's)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    if model:
        p.add_argument("--model", choices=("paper", "consistent"), default="paper",
                       help="rigid-body model linearised at hover (default: paper, eq. 6/7 as printed)")
        p.add_argument("--horizon", type=quantity("horizon_s"), default=1.0, help="Gramian horizon [s] (default 1)")


def register(subparsers) -> None:
    """Add ``featherstar robot analyze|detach|show``."""
    p = subparsers.add_parser("robot", help="robot configuration: controllability and detachment")
    sub = p.add_subparsers(dest="robot_command", metavar="ACTION", required=True)

    a = sub.add_parser("analyze", help="rank, wrench and Gramian measures of a configuration")
    _common(a)
    a.set_defaults(func=_analyze)

    d = sub.add_parser("detach", help="choose feathers to shed (eq. 8 thrust or eq. 9 controllability)")
    _common(d)
    d.add_argument("--objective", choices=("thrust", "controllability"), required=True)
    d.add_argument("--weights", type=nonempty_str, help="eq. 8 weights KT,KROLL,KPITCH (e.g. 1,-1,-1)")
    d.add_argument("--signed", action="store_true",
                   help="eq. 8 with signed torques (default: magnitudes |tau|, so negative weights penalise turning)")
    d.add_argument("--max-shed", type=nonnegative_int, default=None, help="shed at most K feathers")
    d.add_argument("--tie-break", choices=("logdet", "min_eig", "trace"), default="logdet",
                   help="eq. 9 measure that separates equal ranks (default logdet)")
    d.add_argument("--method", choices=("auto", "exhaustive", "beam"), default="auto",
                   help="search (default auto: exhaustive up to 2^16 candidates, else beam)")
    d.add_argument("--beam-width", type=int_at_least(1, 100000, "a wider beam is an exhaustive search"), default=32,
                   help="beam width (default 32)")
    d.set_defaults(func=_detach)

    s = sub.add_parser("show", help="draw a configuration (terminal; PNG with --out)")
    _common(s, model=False)
    s.add_argument("--out", type=output_file(".png", ".svg", ".pdf"), help="write a PNG top view here")
    s.set_defaults(func=_show)
