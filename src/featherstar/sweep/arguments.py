"""The posterior-draw flags of every command that runs a study over a model file's posterior
(``featherstar sweep``, ``featherstar optimize``), defined once; ``sweep.study.posterior_choice``
checks them once. Imports nothing heavy (``--help`` stays fast)."""

from __future__ import annotations

import argparse

from featherstar.cli_types import positive_int
from featherstar.sweep.defaults import DEFAULT_DRAWS, DEFAULT_SEED


def add_posterior_arguments(p: argparse.ArgumentParser, use: str) -> None:
    """``--posterior-draws K`` and ``--posterior-seed N``; ``use`` says what the command does with
    the K rows (the help text's middle)."""
    p.add_argument("--posterior-draws", type=positive_int, metavar="K",
                   help=f"with a model file holding a [posterior]: {use} (default {DEFAULT_DRAWS})")
    p.add_argument("--posterior-seed", type=positive_int, metavar="N",
                   help=f"seed of the choice of posterior rows (default {DEFAULT_SEED})")
