"""The one command-line entry point, ``featherstar``, with a subcommand per concept.

Each concept's package has a ``cli`` module with ``register(subparsers)``, which adds its
subcommands and sets ``func`` on them; ``func(args)`` returns the exit code. Data go to stdout
(one JSON object with ``--json``), logs and progress to stderr. Exit codes: 0 success, 2 bad
input (argparse's convention), 3 a simulation that failed, 4 a device error.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from typing import Sequence

from featherstar import __version__
from featherstar.errors import SimulationDiverged
from featherstar.extras import missing_extra_message
from featherstar.output import EXIT_BAD_INPUT, EXIT_SIMULATION_FAILED
from featherstar.paths import OutputError

#: Modules that add subcommands, in the order their help is listed.
COMMAND_MODULES = [
    "featherstar.feather.cli",
    "featherstar.robot.cli",
    "featherstar.swim.cli",
    "featherstar.sweep.cli",
    "featherstar.optimize.cli",
    "featherstar.device.cli",
    "featherstar.console.cli",
    "featherstar.rig.cli",
    "featherstar.track.cli",
    "featherstar.calibrate.cli",  # after track.cli: adds `compare thrust` to its `compare`
    "featherstar.report.run",
    "featherstar.warmup",
]

def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="featherstar",
        description="Simulate, design, control and drive a feather-star swimming robot.",
    )
    parser.add_argument("--version", action="version", version=f"featherstar {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output on stderr")
    parser.add_argument("-q", "--quiet", action="store_true", help="only warnings and errors on stderr")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse's own exit (bad value: 2, --help: 0), as a return code
        return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
    logging.basicConfig(level=logging.WARNING - 10 * min(args.verbose, 2), stream=sys.stderr,
                        format="%(levelname)s %(name)s: %(message)s")
    # Our own progress messages (INFO) show by default; other libraries' only with -v.
    logging.getLogger("featherstar").setLevel(
        logging.WARNING if args.quiet else logging.DEBUG if args.verbose > 1 else logging.INFO)
    # The command line as typed, for the `history` of the files it writes (featherstar.netcdf).
    import shlex

    args.command_line = shlex.join(["featherstar", *(sys.argv[1:] if argv is None else argv)])
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return EXIT_BAD_INPUT
    try:
        from tqdm.contrib.logging import logging_redirect_tqdm

        # Log records go through tqdm.write while a progress bar is drawn, so they do not break it.
        with logging_redirect_tqdm(loggers=[logging.getLogger()]):
            return int(args.func(args) or 0)
    except OutputError as exc:  # disk full or another failed write: named file, nothing replaced
        print(f"featherstar: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except SimulationDiverged as exc:
        print(f"featherstar: simulation failed: {exc}", file=sys.stderr)
        return EXIT_SIMULATION_FAILED
    except ModuleNotFoundError as exc:
        hint = missing_extra_message(exc)
        if hint is None:
            raise
        print(f"featherstar: error: {hint}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (ValueError, KeyError, FileNotFoundError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        print(f"featherstar: error: {msg}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("featherstar: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader of stdout went away (e.g. `| head`): stop quietly, as Unix tools do.
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
