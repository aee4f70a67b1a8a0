"""``featherstar device list`` (the host's serial ports, the Uno marked) and ``featherstar device
flash`` (avrdude, then HELLO to confirm the version)."""

from __future__ import annotations

import dataclasses
import sys

from featherstar.cli_types import input_file, nonempty_str, quantity


def _print(args, obj: dict, text: str) -> None:
    from featherstar.output import print_json

    if args.json:
        print_json(obj)
    else:
        print(text)


def _list(args) -> int:
    from featherstar.device.ports import list_ports

    ports = list_ports()
    obj = {"ports": [p.as_dict() for p in ports], "uno_ports": [p.device for p in ports if p.is_uno]}
    lines = []
    for p in ports:
        mark = f"  <- {p.board}" if p.board else ""
        lines.append(f"{p.device:16s} {p.usb_id or '-':9s}  {p.description}{mark}")
    if not ports:
        lines.append("no serial ports found (is the board plugged in? on Linux, is the user in the dialout group?)")
    elif not obj["uno_ports"]:
        lines.append("no port with an Arduino Uno's USB ids")
    _print(args, obj, "\n".join(lines))
    return 0


def _flash(args) -> int:
    from featherstar.device import limits as L
    from featherstar.output import device_error
    from featherstar.device.driver import Device
    from featherstar.device.errors import DeviceError
    from featherstar.device.flash import plan_flash, run_avrdude

    plan = plan_flash(args.port, rig=args.rig, hex_file=args.hex)  # FlashSetupError (ValueError): exit 2
    print(f"flashing {plan.hex_file} to {args.port}: {' '.join(plan.command)}", file=sys.stderr, flush=True)
    try:
        run_avrdude(plan)
        with Device(args.port, timeout=args.timeout) as d:  # the Uno resets on open; Device waits for HELLO
            info = d.info
            if info is None:
                raise DeviceError(f"board at {args.port} sent no HELLO info after flashing")
    except DeviceError as exc:
        return device_error(exc)
    expected = (L.FW_MAJOR, L.FW_MINOR, L.FW_PATCH)
    problems = []
    if plan.rig is not None and info.rig != plan.rig:
        problems.append(f"the board reports the {'rig' if info.rig else 'robot'} build, expected the "
                        f"{'rig' if plan.rig else 'robot'} build")
    if tuple(info.firmware) != expected:
        problems.append(f"the board runs firmware {'.'.join(map(str, info.firmware))}, this featherstar expects "
                        f"{'.'.join(map(str, expected))} (rebuild with `make -C firmware`)")
    obj = {"port": args.port, "hex": str(plan.hex_file), "avrdude": plan.command, **dataclasses.asdict(info),
           "expected_firmware": list(expected), "confirmed": not problems, "problems": problems}
    text = (f"flashed {plan.hex_file} to {args.port}; HELLO: protocol {info.protocol[0]}.{info.protocol[1]}, "
            f"firmware {'.'.join(map(str, info.firmware))}{' (rig build)' if info.rig else ''}")
    if problems and plan.rig is None:  # a --hex of unknown build: a version difference may be intended
        for p in problems:
            print(f"featherstar: warning: {p}", file=sys.stderr)
        problems = []
    _print(args, obj, text)
    if problems:
        return device_error(DeviceError("flashed, but " + "; ".join(problems)))
    return 0


def register_board_commands(sub) -> None:
    """Add ``list`` and ``flash`` to the ``device`` subcommands ``sub``."""
    p = sub.add_parser("list", help="list the serial ports, with the Arduino Uno's USB ids marked")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=_list)

    p = sub.add_parser("flash", help="write the firmware to the board with avrdude, then confirm its version")
    p.add_argument("--port", type=nonempty_str, required=True, metavar="PORT",
                   help="the board's serial port, e.g. /dev/ttyACM0 (`featherstar device list` finds it)")
    p.add_argument("--rig", action="store_true", help="the thrust-rig build (firmware/build/featherstar-rig.hex)")
    p.add_argument("--hex", type=input_file, metavar="FILE",
                   help="Intel hex to write instead of the one `make -C firmware` built")
    p.add_argument("--timeout", type=quantity("reply_timeout_s"), default=1.0,
                   help="seconds to wait for each reply when confirming (default 1)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=_flash)
