"""The one command-line entry point, ``featherstar``, with a subcommand per concept.

Each concept's package has a ``cli`` module with ``register(subparsers)``, which adds its
subcommands and sets ``func`` on them; ``func(args)`` returns the exit code. Data go to stdout
(one JSON object with ``--json``), logs and progress to stderr. Exit codes: 0 success, 2 bad
input (argparse's convention), 3 a simulation that failed, 4 a device error, 5 a fit that did not
converge (``calibrate``: written, marked so).

The parser is built for the command line at hand (issue 14: every help in under 0.3 s):
``COMMANDS`` names, per command, the modules that register it and its one-line help, so
``featherstar --help`` lists the commands without importing any of their modules and
``featherstar CMD ...`` imports only CMD's. tests/core/test_cli_startup.py checks that the table
and the modules agree (same commands, same help lines, same parsers).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from typing import Iterable, NamedTuple, Sequence

from featherstar import __version__
from featherstar.errors import SimulationDiverged
from featherstar.extras import missing_extra_message
from featherstar.output import EXIT_BAD_INPUT, EXIT_SIMULATION_FAILED
from featherstar.paths import OutputError


class Command(NamedTuple):
    """Where a top-level command comes from: the modules whose ``register`` build it (in that
    order) and the help line ``featherstar --help`` shows (the same text the module gives)."""

    modules: tuple[str, ...]
    help: str


#: Every top-level command, in the order ``featherstar --help`` lists them.
COMMANDS: dict[str, Command] = {
    "feather": Command(("featherstar.feather.cli",), "simulate one flexible feather"),
    "robot": Command(("featherstar.robot.cli",), "robot configuration: controllability and detachment"),
    "swim": Command(("featherstar.swim.cli",), "simulate the robot swimming (6-DOF or on a rod)"),
    "plan": Command(("featherstar.swim.cli",), "plan which feathers to shed, and when, to reach a goal"),
    "sweep": Command(("featherstar.sweep.cli",), "run a feather design grid (resumable; local or Dask)"),
    "optimize": Command(("featherstar.optimize.cli",), "CMA-ES search for the feather and stroke of most thrust"),
    # console.cli adds `device mission` and needs device.cli's `device` first
    "device": Command(("featherstar.device.cli", "featherstar.console.cli"),
                      "talk to the robot's board (or the sim:// twin)"),
    "console": Command(("featherstar.device.cli", "featherstar.console.cli"),
                       "the operator's console: drive the board live from a web page"),
    "rig": Command(("featherstar.rig.cli",), "the thrust rig (load cell under one flapping feather)"),
    "track": Command(("featherstar.track.cli",), "measure swims and feathers from video"),
    # calibrate.cli adds `compare thrust` to track.cli's `compare`
    "compare": Command(("featherstar.track.cli", "featherstar.calibrate.cli"), "a tracked run beside a simulated one"),
    "calibrate": Command(("featherstar.calibrate.cli",), "fit the model's physical parameters to measurements"),
    "reproduce": Command(("featherstar.report.run",), "run the main job: the reproduction report"),
    "warmup": Command(("featherstar.warmup",), "compile the simulation kernels once (after install)"),
}

#: Modules that add subcommands, in the order they register (each once). A test may narrow it to
#: one concept's module; commands of the modules left out are then listed but not built.
COMMAND_MODULES = list(dict.fromkeys(m for c in COMMANDS.values() for m in c.modules))


def command_in(argv: Sequence[str]) -> str | None:
    """The top-level command named in ``argv`` (None when there is none or it is unknown).

    The top-level options (``-v``, ``-q``, ``--version``, ``-h``) take no value, so the command is
    the first word that is not an option.
    """
    for word in argv:
        if word == "--":
            continue
        if not word.startswith("-"):
            return word if word in COMMANDS else None
    return None


def build_parser(commands: Iterable[str] | None = None) -> argparse.ArgumentParser:
    """The argument parser, with the subcommands of ``commands`` built in full (None: all).

    The other commands are listed with their help line only, so their modules are not imported.
    Raises ValueError for a name that is not a command.
    """
    wanted = list(COMMANDS) if commands is None else list(commands)
    unknown = [c for c in wanted if c not in COMMANDS]
    if unknown:
        raise ValueError(f"unknown command(s) {unknown}: expected one of {', '.join(COMMANDS)}")
    parser = argparse.ArgumentParser(
        prog="featherstar",
        description="Simulate, design, control and drive a feather-star swimming robot.",
    )
    parser.add_argument("--version", action="version", version=f"featherstar {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output on stderr")
    parser.add_argument("-q", "--quiet", action="store_true", help="only warnings and errors on stderr")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    needed = {m for c in wanted for m in COMMANDS[c].modules}
    for name in COMMAND_MODULES:
        if name in needed:
            importlib.import_module(name).register(subparsers)
    # What the modules did not build: the name and help line only (listed in `--help`).
    for name, command in COMMANDS.items():
        if name not in subparsers.choices:
            subparsers.add_parser(name, help=command.help)
    return parser


def main(argv: Sequence[str] | None = None, *, own_process: bool = False) -> int:
    """Run the command line ``argv`` (``sys.argv[1:]`` when None); returns the exit code.

    ``own_process``: the command is the whole of this process (``run``, the console script), so a
    command may spend a fork on a helper that prepares its last step (``featherstar.sidecar``),
    and dask is hidden unless the command runs on a scheduler (``extras.hide_unused``: xarray
    would import it for nothing); a caller in Python (a test, a notebook, a benchmark) leaves it
    False."""
    words = sys.argv[1:] if argv is None else list(argv)
    command = command_in(words)
    parser = build_parser([] if command is None else [command])
    try:
        args = parser.parse_args(words)
    except SystemExit as exc:  # argparse's own exit (bad value: 2, --help: 0), as a return code
        return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
    logging.basicConfig(level=logging.WARNING - 10 * min(args.verbose, 2), stream=sys.stderr,
                        format="%(levelname)s %(name)s: %(message)s")
    # Our own progress messages (INFO) show by default; other libraries' only with -v.
    logging.getLogger("featherstar").setLevel(
        logging.WARNING if args.quiet else logging.DEBUG if args.verbose > 1 else logging.INFO)
    # The command line as typed, for the `history` of the files it writes (featherstar.netcdf).
    import shlex

    args.command_line = shlex.join(["featherstar", *words])
    args.own_process = own_process
    if own_process and not getattr(args, "scheduler", None):  # only `sweep --scheduler` uses dask
        from featherstar.extras import hide_unused

        hide_unused()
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


def run() -> None:
    """The console script (and ``python -m featherstar``): ``main``, then exit without the
    interpreter's teardown.

    The Python exit handlers run (log handlers flushed, ``atexit`` callbacks) and the standard
    streams are flushed; what is skipped is the unloading of some 1,900 modules and of the
    compiled kernels, which took 0.5-0.6 s after every sweep (``benchmarks/bench_sweep.py``).
    Every file a command writes is closed (and renamed into place) before ``main`` returns. Under
    a profiler or a tracer (cProfile, coverage) the normal exit runs, so that they write their data,
    and so it does while a thread other than the main one is running (the normal exit joins it).
    """
    import atexit
    import os
    import threading

    code = main(own_process=True)
    if sys.getprofile() is not None or sys.gettrace() is not None:
        raise SystemExit(code)  # a profiler or coverage (python -m cProfile -m featherstar) writes at exit
    if any(t is not threading.main_thread() and not t.daemon for t in threading.enumerate()):
        raise SystemExit(code)  # a thread still running: the normal exit joins it
    atexit._run_exitfuncs()
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):  # a closed or broken stream: leave it to the normal exit
        raise SystemExit(code)
    os._exit(code)
