"""``featherstar device mission``: run an events file on the board from the command line (or
``--dry-run``: check it and show the predicted path), through the same session and mission runner
as the console (``featherstar.console.mission``)."""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

from featherstar.console import commands as C
from featherstar.console.mission import load_mission, predict, run_mission
from featherstar.device.limits import N_LAYERS


def add_mission_flags(p) -> None:
    from featherstar.cli_types import input_file, nonempty_str, output_file, quantity

    p.add_argument("--events", type=input_file, required=True, metavar="FILE",
                   help="TOML of [[event]] tables (time_s, detach = [LAYER, SLOT], layer_on / layer_off = LAYER), "
                        "as `featherstar swim --events` takes; listed in time order")
    p.add_argument("--port", type=nonempty_str, required=True, metavar="URL",
                   help="serial port or pyserial URL (sim:// for the twin)")
    p.add_argument("--duration", type=quantity("duration_s"), help="mission length [s] (default: last event + 2 s)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--dry-run", action="store_true",
                   help="check the file and simulate it with `featherstar swim` (predicted path); nothing is sent")
    p.add_argument("--feathers", choices=("tables", "flexible"), default="tables",
                   help="with --dry-run: the feather model of the prediction, as `featherstar swim --feathers` "
                        "(flexible: every feather a chain riding the body, through the servo model)")
    p.add_argument("--preset", type=int, choices=(1, 2, 3), help="stroke: the report's controller 1, 2 or 3 "
                                                                 "(default 1 unless --rise/--fall/--hold)")
    p.add_argument("--rise", type=quantity("rise_s"), help="custom stroke: power-stroke time [s]")
    p.add_argument("--fall", type=quantity("fall_s"), help="custom stroke: return-stroke time [s]")
    p.add_argument("--hold", type=quantity("hold_s"), help="custom stroke: hold time [s]")
    p.add_argument("--amplitude-deg", type=quantity("amplitude_deg"), default=40.0,
                   help="stroke amplitude [deg] (default 40)")
    p.add_argument("--shape", choices=("cosine", "linear"), default="cosine")
    p.add_argument("--layers-on", default="1,2", help="layers flapping from t = 0 (default 1,2; '' for none)")
    p.add_argument("--record", type=output_file(), metavar="FILE",
                   help="session file (default mission-YYYYmmdd-HHMMSS.jsonl)")
    p.add_argument("--timeout", type=quantity("reply_timeout_s"), default=1.0,
                   help="seconds to wait for each reply (default 1)")


def _stroke_from_args(args) -> C.StrokeRequest:
    custom = [v is not None for v in (args.rise, args.fall, args.hold)]
    msg = {"amplitude_deg": args.amplitude_deg, "shape": args.shape}
    if any(custom):
        if not all(custom) or args.preset is not None:
            raise ValueError("a custom mission stroke needs all of --rise, --fall and --hold, and no --preset")
        msg.update(rise_s=args.rise, fall_s=args.fall, hold_s=args.hold)
        return C.stroke_request(msg, {})
    preset = args.preset or 1
    from featherstar.swim.experiments import CONTROLLERS, controller3

    presets = {1: CONTROLLERS["controller 1"], 2: CONTROLLERS["controller 2"]}
    if preset == 3:
        presets[3] = controller3(False)
    return C.stroke_request(dict(msg, preset=preset), presets)


def _layers_on(text: str) -> tuple[int, ...]:
    try:
        layers = tuple(C.layer(int(v)) for v in text.split(",") if v.strip())
    except ValueError:
        raise ValueError(f"--layers-on must be comma-separated layer numbers 1..{N_LAYERS}, got {text!r}") from None
    twice = sorted({k for k in layers if layers.count(k) > 1})
    if twice:
        raise ValueError(f"--layers-on names layer {twice[0]} more than once, got {text!r}; give each layer once")
    return layers


def run_mission_cli(args) -> int:
    from featherstar.console.recorder import Recorder
    from featherstar.console.session import ConsoleSession
    from featherstar.device.errors import DeviceError
    from featherstar.output import EXIT_DEVICE_ERROR, device_error, print_json

    stroke = _stroke_from_args(args)
    mission = load_mission(args.events, stroke, args.duration, _layers_on(args.layers_on))
    if args.dry_run:
        pred = predict(mission, feathers=args.feathers)
        obj = {"dry_run": True, "feathers": args.feathers, "events_file": str(args.events),
               "duration_s": mission.duration, "stroke": stroke.as_dict(), "layers_on": list(mission.layers_on),
               "events": [dataclasses.asdict(e) for e in mission.events], "predicted": pred}
        if args.json:
            print_json(obj)
        else:
            s = pred["summary"]
            print(f"mission {args.events}: {len(mission.events)} events over {mission.duration:g} s (nothing sent)")
            for e in mission.events:
                print(f"  {e.time:8.3f} s  {e.kind:9s} layer {e.layer}" + (f" slot {e.slot}" if e.slot else ""))
            print("predicted final position [m]: " + ", ".join(f"{v:.3f}" for v in s["final_position_m"])
                  + f"; mean speed {s['mean_speed_m_s']:.3f} m/s; heading change {s['heading_change_deg']:.1f} deg")
        return 0
    record = Path(args.record) if args.record else Path(f"mission-{time.strftime('%Y%m%d-%H%M%S')}.jsonl")
    recorder = Recorder(record, {"port": args.port, "command": "device mission", "events_file": str(args.events)})
    session = ConsoleSession(args.port, recorder=recorder, timeout=args.timeout)

    def show(row: dict) -> None:
        if not args.json:
            print(f"  {row['executed_s']:8.3f} s (planned {row['time_s']:g})  {row['kind']:9s} layer {row['layer']}"
                  + (f" slot {row['slot']}" if row["slot"] else "") + f": {row['reply']}", flush=True)

    try:
        session.open(load_presets=False)
        try:
            result = run_mission(session, mission, on_event=show)
        finally:
            session.close()
    except DeviceError as exc:
        recorder.close(error=str(exc))
        return device_error(exc)
    result = {"port": args.port, "events_file": str(args.events), "record": str(record), **result}
    if args.json:
        print_json(result)
    else:
        print(f"mission {result['stopped']}: {len(result['events'])} events, all layers stopped at neutral; "
              f"detached now: {' '.join(result['detached']) or 'none'}; recorded to {record}")
    if result["stopped"] == "interrupted":
        print(f"interrupted: the board got an emergency stop (solenoids cut, servos at neutral) and stays latched; "
              f"`featherstar device clear --port {args.port}` ends the latch", file=sys.stderr)
        return 130
    return 0 if all(e["ok"] for e in result["events"]) else EXIT_DEVICE_ERROR
