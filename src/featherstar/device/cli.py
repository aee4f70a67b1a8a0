"""``featherstar device info|run|detach``: talk to the board (or the sim:// twin) from the shell."""

from __future__ import annotations

import argparse
import dataclasses
import time
from typing import TYPE_CHECKING

from featherstar.constants import MAX_STROKE_AMPLITUDE_DEG
from featherstar.device.config import ServoConfig
from featherstar.device.driver import Device, parse_target
from featherstar.device.errors import DeviceError
from featherstar.stroke.shapes import SHAPES
from featherstar.cli_types import finite_float, int_at_least, nonempty_str, quantity
from featherstar.device import limits as L
from featherstar.output import device_error

if TYPE_CHECKING:
    from featherstar.stroke import Stroke

# featherstar.stroke's profile (numpy) is imported by the commands that send a stroke, so that
# `featherstar device --help` answers at once (issue 14).


def add_port_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--port", type=nonempty_str, required=True, metavar="URL",
                   help="serial port or pyserial URL: /dev/ttyACM0, sim:// (the twin), sim://?rig=1, ...")
    p.add_argument("--timeout", type=quantity("reply_timeout_s"), default=1.0,
                   help="seconds to wait for each reply (default 1)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def board_amplitude_deg(text: str) -> float:
    """A stroke amplitude [deg] the board takes: in (0, AMPLITUDE_MAX_CDEG / 100], the mechanism's
    40 deg (``firmware/protocol_limits.toml``; the firmware, the twin and the console refuse more)."""
    v = finite_float(text)
    high = L.AMPLITUDE_MAX_CDEG / 100.0
    if not 0.0 < v <= high:
        raise argparse.ArgumentTypeError(f"expected an amplitude in (0, {high:g}] deg, the mechanism's largest "
                                         f"(the board refuses more), got {text!r}")
    return v


board_amplitude_deg.bounds = (0.0, L.AMPLITUDE_MAX_CDEG / 100.0, False, True)  # type: ignore[attr-defined]


def add_stroke_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--rise", type=quantity("rise_s"), required=True, help="power-stroke time 0 -> A [s]")
    p.add_argument("--fall", type=quantity("fall_s"), required=True, help="return-stroke time A -> 0 [s]")
    p.add_argument("--hold", type=quantity("hold_s"), required=True, help="hold after each stroke [s]")
    p.add_argument("--amplitude-deg", type=board_amplitude_deg, default=MAX_STROKE_AMPLITUDE_DEG,
                   help="stroke amplitude [deg] (default 40, the mechanism's largest)")
    p.add_argument("--shape", choices=tuple(SHAPES), default="cosine", help="ramp shape (default cosine)")


def stroke_from_args(args) -> Stroke:
    from featherstar.stroke import Stroke

    return Stroke.from_deg(args.rise, args.fall, args.hold, args.amplitude_deg, args.shape)


def _output(args, obj: dict, text: str) -> None:
    from featherstar.output import print_json

    if args.json:
        print_json(obj)
    else:
        print(text)


def _status_text(st) -> str:
    layers = ", ".join(f"layer {i + 1}: cycle {ls.cycle} phase {ls.phase_ms} ms angle {ls.angle_deg:.2f} deg "
                       f"pulse {ls.pulse_us} us" for i, ls in enumerate(st.layers))
    flags = [n for n in ("estop", "running", "armed", "telemetry", "solenoid_on", "cooling", "watchdog_tripped")
             if getattr(st, n)]
    return (f"state: {' '.join(flags) or 'idle'}; detached: {' '.join(f'{a}:{b}' for a, b in st.detached) or 'none'}\n"
            f"{layers}\nbad frames {st.bad_frames}, last error {st.last_error}, watchdog trips {st.watchdog_trips}")


def _info(args) -> int:
    try:
        with Device(args.port, timeout=args.timeout) as d:
            info, st = d.info, d.status()
            if info is None:
                raise DeviceError("board sent no HELLO info")
    except DeviceError as exc:
        return device_error(exc)
    obj = {"port": args.port, **dataclasses.asdict(info), "status": st.as_dict()}
    text = (f"{args.port}: protocol {info.protocol[0]}.{info.protocol[1]}, firmware "
            f"{'.'.join(map(str, info.firmware))}{' (rig build)' if info.rig else ''}, "
            f"{info.n_layers} layers x {info.n_slots} slots, servo frame {info.frame_us} us, "
            f"detach pulse <= {info.pulse_hard_max_ms} ms\n" + _status_text(st))
    _output(args, obj, text)
    return 0


def _stroke_json(stroke: Stroke, amplitude_deg: float) -> dict:
    """A stroke in the package's JSON style (SI suffixes, degrees at the edge, as given)."""
    return {"rise_s": stroke.rise, "fall_s": stroke.fall, "hold_s": stroke.hold,
            "amplitude_deg": amplitude_deg, "shape": stroke.shape}


def _run(args) -> int:
    stroke = stroke_from_args(args)
    layers = sorted(set(args.layer or [1]))
    duration = args.duration if args.duration is not None else 10 * stroke.period
    if not duration > 0:
        raise ValueError(f"duration must be > 0 s, got {duration!r}")
    servo = None
    if any(v is not None for v in (args.servo_min_us, args.servo_max_us, args.servo_center_us, args.trim_us,
                                    args.us_per_deg)):
        d0 = ServoConfig()
        servo = ServoConfig(
            min_us=d0.min_us if args.servo_min_us is None else args.servo_min_us,
            max_us=d0.max_us if args.servo_max_us is None else args.servo_max_us,
            center_us=d0.center_us if args.servo_center_us is None else args.servo_center_us,
            trim_us=d0.trim_us if args.trim_us is None else args.trim_us,
            us_per_deg=d0.us_per_deg if args.us_per_deg is None else args.us_per_deg)
    try:
        with Device(args.port, timeout=args.timeout) as d:
            for layer in layers:
                if servo is not None:
                    d.set_servo(layer, servo)
                d.set_stroke(layer, stroke, offset_deg=args.offset_deg, direction=args.direction)
            d.start(layers)
            t0 = time.monotonic()
            try:
                d.keepalive(duration)
                st = d.status()
            finally:
                d.stop()
            elapsed = time.monotonic() - t0
    except DeviceError as exc:
        return device_error(exc)
    obj = {"port": args.port, "layers": layers, "stroke": _stroke_json(stroke, args.amplitude_deg),
           "period_s": stroke.period,
           "duration_s": elapsed, "board_time_ms": st.time_ms, "cycles": [st.layers[i - 1].cycle for i in layers],
           "watchdog_tripped": st.watchdog_tripped, "status_before_stop": st.as_dict()}
    _output(args, obj, f"ran layer(s) {layers} for {elapsed:.2f} s ({st.time_ms} ms board time, "
                       f"{st.layers[layers[0] - 1].cycle} full cycles), then stopped at neutral")
    if st.watchdog_tripped:
        return device_error(DeviceError("the board's watchdog stopped the stroke (board event WATCHDOG: no valid "
                                        "frame from the host within its watchdog time); the host or the link "
                                        f"to {args.port} stalled"))
    return 0


def _detach(args) -> int:
    layer, slot = parse_target(args.target)
    try:
        with Device(args.port, timeout=args.timeout) as d:
            pulse = d.detach(layer, slot, args.pulse_ms)
            st = d.status()
    except DeviceError as exc:
        return device_error(exc)
    obj = {"port": args.port, "layer": layer, "slot": slot, "pulse_ms": pulse,
           "detached": [f"{a}:{b}" for a, b in st.detached]}
    _output(args, obj, f"detached {layer}:{slot} (solenoid pulse {pulse} ms); detached now: "
                       f"{' '.join(obj['detached'])}")
    return 0


def _refit(args) -> int:
    targets = [parse_target(t) for t in args.targets]
    try:
        with Device(args.port, timeout=args.timeout) as d:
            left = d.refit(targets)
    except DeviceError as exc:
        return device_error(exc)
    obj = {"port": args.port, "refitted": args.targets, "detached": [f"{a}:{b}" for a, b in left]}
    _output(args, obj, f"refitted {' '.join(args.targets)}; still detached: {' '.join(obj['detached']) or 'none'}")
    return 0


def _estop(args) -> int:
    try:
        with Device(args.port, timeout=args.timeout) as d:
            d.estop()
            st = d.status()
    except DeviceError as exc:
        return device_error(exc)
    obj = {"port": args.port, "estop": st.estop, "solenoid_on": st.solenoid_on, "running": st.running}
    _output(args, obj, "emergency stop: solenoids cut, servos at neutral, arming dropped; START, ARM and FIRE are "
                       f"refused until `featherstar device clear --port {args.port}`")
    return 0


def _clear(args) -> int:
    try:
        with Device(args.port, timeout=args.timeout) as d:
            was = d.status().estop
            d.clear_estop()
            st = d.status()
    except DeviceError as exc:
        return device_error(exc)
    obj = {"port": args.port, "was_latched": was, "estop": st.estop}
    _output(args, obj, "emergency stop cleared" if was else "the emergency stop was not latched; nothing to clear")
    return 0


def register(subparsers) -> None:
    device = subparsers.add_parser("device", help="talk to the robot's board (or the sim:// twin)")
    sub = device.add_subparsers(dest="device_command", metavar="SUBCOMMAND", required=True)

    p = sub.add_parser("info", help="handshake and print the board's version and state")
    add_port_flags(p)
    p.set_defaults(func=_info)

    p = sub.add_parser("run", help="run a stroke on the board, then stop at neutral")
    add_port_flags(p)
    p.add_argument("--layer", type=int, choices=(1, 2), action="append",
                   help="layer to drive (repeat for both; default 1)")
    add_stroke_flags(p)
    p.add_argument("--offset-deg", type=quantity("offset_deg"), default=0.0,
                   help="servo angle of the stroke's zero [deg]")
    p.add_argument("--direction", type=int, choices=(1, -1), default=1, help="servo direction (+1 or -1)")
    p.add_argument("--duration", type=quantity("duration_s"), help="seconds to run (default 10 stroke periods)")
    p.add_argument("--servo-min-us", type=quantity("servo_pulse_us"),
                   help="servo pulse range: shortest pulse [us] (default 1000)")
    p.add_argument("--servo-max-us", type=quantity("servo_pulse_us"), help="longest pulse [us] (default 2000)")
    p.add_argument("--servo-center-us", type=quantity("servo_pulse_us"),
                   help="pulse at the servo's centre [us] (default 1500)")
    p.add_argument("--trim-us", type=quantity("servo_trim_us"),
                   help="per-servo trim added to the centre [us] (default 0)")
    p.add_argument("--us-per-deg", type=quantity("us_per_deg"), help="servo scale [us/deg] (default 10)")
    p.set_defaults(func=_run)

    p = sub.add_parser("detach", help="release one feather (arm + fire; irreversible)")
    add_port_flags(p)
    p.add_argument("target", type=nonempty_str, metavar="LAYER:SLOT", help="e.g. 1:3 (layer 1..2, slot 1..6)")
    p.add_argument("--pulse-ms", type=int_at_least(1, 500, "the solenoid's longest pulse is 500 ms"),
                   help="solenoid pulse [ms] (default: the board's, 200; max 500)")
    p.set_defaults(func=_detach)

    p = sub.add_parser("refit", help="tell the board that feathers were put back (clears their detached state)")
    add_port_flags(p)
    p.add_argument("targets", nargs="+", type=nonempty_str, metavar="LAYER:SLOT")
    p.set_defaults(func=_refit)

    p = sub.add_parser("estop", help="emergency stop: cut every solenoid at once, servos to neutral, latch "
                                     "(START/ARM/FIRE refused until `device clear`, across resets too)")
    add_port_flags(p)
    p.set_defaults(func=_estop)

    p = sub.add_parser("clear", help="end the board's emergency-stop latch")
    add_port_flags(p)
    p.set_defaults(func=_clear)

    from featherstar.device.board_cli import register_board_commands

    register_board_commands(sub)
