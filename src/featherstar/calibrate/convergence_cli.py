"""What the fits' commands (`calibrate feather`, `calibrate swim`) share about a fit that stops on
its evaluation limit: the --max-evaluations flag, the exit codes of their help, and the message and
exit code of a fit that did not converge. Its own module, so that both commands' modules import
it and neither imports the other."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from featherstar.cli_types import quantity
from featherstar.output import EXIT_NOT_CONVERGED

#: --max-evaluations' default (featherstar.calibrate.least_squares.MAX_EVALUATIONS; not imported,
#: so that `calibrate --help` loads no numerical module; tests/calibrate check they agree).
MAX_EVALUATIONS = 40
#: The exit codes of `calibrate feather` and `calibrate swim`, the epilog of their help.
EXIT_CODES = (f"exit codes: 0 converged; 2 bad input (nothing simulated, nothing written); 3 a simulation failed; "
              f"{EXIT_NOT_CONVERGED} the fit did not converge (its best local fit stopped at --max-evaluations): "
              "the outputs are written with converged false, stderr names the limit and the last cost, and the "
              "evaluated points stay in DIR, so a rerun with a larger --max-evaluations resumes from them; "
              "130 interrupted (a rerun resumes too)")


def add_max_evaluations(p: argparse.ArgumentParser) -> None:
    """Add ``--max-evaluations N`` (each local least-squares fit's residual evaluations) and the
    exit codes' epilog to a fit's parser."""
    p.add_argument("--max-evaluations", type=quantity("max_evaluations"), default=MAX_EVALUATIONS, metavar="N",
                   help=f"residual evaluations each local fit may spend (default {MAX_EVALUATIONS}); a fit that stops "
                        f"on it exits {EXIT_NOT_CONVERGED}, marked not converged; rerun with a larger N to resume")
    p.epilog = EXIT_CODES


def not_converged_exit(summary: dict, kept: Path, start_flag: str) -> int:
    """0 when ``summary`` (fit.json's object) converged; else the reason on stderr and
    EXIT_NOT_CONVERGED (the outputs are already written, marked; ``kept`` holds the evaluations;
    ``start_flag`` is the command's flag of start values)."""
    if summary["converged"]:
        return 0
    print(f"featherstar: fit not converged: {summary['not_converged']}. The outputs are written with "
          f"\"converged\": false; the evaluated points stay in {kept}, so a rerun with a larger --max-evaluations "
          f"resumes from them; or check the data's settings and start elsewhere ({start_flag})", file=sys.stderr)
    return EXIT_NOT_CONVERGED


def print_not_converged(summary: dict) -> None:
    """The text report's line for a fit that did not converge (nothing when it did)."""
    if not summary["converged"]:
        print(f"NOT CONVERGED: {summary['not_converged']}")
