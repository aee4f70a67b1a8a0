"""``featherstar console`` (the operator's web page) and ``featherstar device mission``."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from featherstar.cli_types import int_at_least, nonempty_str, output_file, quantity
from featherstar.output import EXIT_BAD_INPUT, device_error


def _default_record(prefix: str) -> Path:
    return Path(f"{prefix}-{time.strftime('%Y%m%d-%H%M%S')}.jsonl")


def _console(args) -> int:
    from featherstar.console.recorder import Recorder
    from featherstar.console.session import ConsoleSession
    from featherstar.device.errors import DeviceError

    try:
        from featherstar.console import server as srv

        srv.require_web_stack()
    except ImportError as exc:
        print(f"featherstar: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if not 0 <= args.http_port <= 65535:
        raise ValueError(f"--http-port must be in 0..65535, got {args.http_port}")
    srv.check_host(args.host)            # before the board is opened
    token = None if srv.is_loopback(args.host) else srv.new_token()
    record = Path(args.record) if args.record else _default_record("console")
    recorder = Recorder(record, {"port": args.port, "command": "console", "host": args.host})
    session = ConsoleSession(args.port, recorder=recorder, timeout=args.timeout, robot=args.robot)
    try:
        session.open()
    except DeviceError as exc:
        recorder.close(error=str(exc))
        return device_error(exc)
    import signal

    def _terminate(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, _terminate)  # a kill stops the robot too
    try:
        # With --http-port 0 the port is known only once bound: until then no Host is allowed
        hosts = srv.allowed_hosts_for(args.host, args.http_port)
        app = srv.create_app(session, token=token, allowed_hosts=set() if args.http_port == 0 and hosts else hosts)
        server = srv.Server(app, args.host, args.http_port)
        server.start()
        app.allowed_hosts = srv.allowed_hosts_for(args.host, server.port)
        urls = srv.urls_for(args.host, server.port, token)
        url = urls[0]
        print(f"featherstar console for {args.port}: {url}", flush=True)
        if len(urls) > 1:
            print(f"also reachable at: {', '.join(urls[1:])}", file=sys.stderr)
        print(f"recording to {record}", file=sys.stderr)
        if token:
            print(f"bound to {args.host}: every request needs the token above (403 without)", file=sys.stderr)
        if args.open:
            import webbrowser

            webbrowser.open(url)
        thread = server._thread
        if thread is None:
            raise RuntimeError("the console's web server thread is not running after start()")
        try:
            while thread.is_alive():
                thread.join(0.5)
        except KeyboardInterrupt:
            print("featherstar: stopping the console (servos to neutral)", file=sys.stderr)
        server.stop()
    finally:
        session.close()
        signal.signal(signal.SIGTERM, previous)
    return 0


def _mission(args) -> int:
    from featherstar.console.mission_cli import run_mission_cli

    return run_mission_cli(args)


def _find_device_subparsers(subparsers):
    device = subparsers.choices.get("device")
    if device is None:
        return None
    for action in device._actions:
        if isinstance(action, argparse._SubParsersAction):
            return action
    return None


def register(subparsers) -> None:
    p = subparsers.add_parser("console", help="the operator's console: drive the board live from a web page")
    p.add_argument("--port", type=nonempty_str, required=True, metavar="URL",
                   help="serial port or pyserial URL: /dev/ttyACM0, the simulated board's pty, sim://, sim://?rig=1")
    p.add_argument("--http-port", type=int_at_least(0, 65535), default=8765,
                   help="web server port (default 8765; 0 picks a free one)")
    p.add_argument("--host", type=nonempty_str, default="127.0.0.1",
                   help="address to bind (default 127.0.0.1; any other prints an access token every request needs)")
    p.add_argument("--open", action="store_true", help="open the page in a web browser")
    p.add_argument("--record", type=output_file(), metavar="FILE",
                   help="session file (JSON Lines, docs/console.md; default console-YYYYmmdd-HHMMSS.jsonl)")
    p.add_argument("--robot", type=nonempty_str, default="paper",
                   help="robot file or preset for the top view (default paper)")
    p.add_argument("--timeout", type=quantity("reply_timeout_s"), default=1.0,
                   help="seconds to wait for each reply (default 1)")
    p.set_defaults(func=_console)

    sub = _find_device_subparsers(subparsers)
    if sub is None:
        raise RuntimeError("featherstar.console.cli registers 'device mission' and must come after "
                           "featherstar.device.cli")
    from featherstar.console.mission_cli import add_mission_flags

    m = sub.add_parser("mission", help="run an events file (as `featherstar swim --events` takes) on the board")
    add_mission_flags(m)
    m.set_defaults(func=_mission)
