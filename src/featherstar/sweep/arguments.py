"""The flags that ``featherstar sweep`` and ``featherstar optimize`` share, defined once: the
posterior draws (``sweep.study.posterior_choice`` checks them once) and the stream speed. Imports
nothing heavy (``--help`` stays fast)."""

from __future__ import annotations

import argparse

from featherstar.cli_types import int_at_least, quantity
from featherstar.sweep.defaults import DEFAULT_DRAWS, DEFAULT_SEED


def add_posterior_arguments(p: argparse.ArgumentParser, use: str) -> None:
    """``--posterior-draws K`` and ``--posterior-seed N``; ``use`` says what the command does with
    the K rows (the help text's middle)."""
    p.add_argument("--posterior-draws", type=int_at_least(1, 10_000, "each draw simulates every design once more"),
                   metavar="K",
                   help=f"with a model file holding a [posterior]: {use} (default {DEFAULT_DRAWS})")
    p.add_argument("--posterior-seed", type=int_at_least(1, 2**32 - 1, "numpy's seeds are 32-bit"), metavar="N",
                   help=f"seed of the choice of posterior rows (default {DEFAULT_SEED})")


def add_inflow_argument(p: argparse.ArgumentParser) -> None:
    """``--inflow-m-s U``: every design flaps in a stream of U against its thrust (the robot's
    cruising speed), so designs are ranked by their thrust while swimming."""
    p.add_argument("--inflow-m-s", type=quantity("inflow_m_s"), metavar="U",
                   help="stream speed against the thrust [m/s]: rank designs by their thrust at the robot's "
                        "cruising speed instead of at rest (default 0, or the config file's options.inflow_m_s)")
