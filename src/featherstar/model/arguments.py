"""``--model-file FILE`` for every simulating command: the argument and its loading."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from featherstar.model.modelfile import Model


def add_model_file_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--model-file FILE`` (a TOML model file, featherstar.model) to ``parser``."""
    from featherstar.cli_types import input_file

    parser.add_argument("--model-file", type=input_file, metavar="FILE", default=None,
                        help="TOML model file overriding physical parameters (modulus, drag, added mass, "
                             "damping, body); see docs/calibrate.md")


def model_from_args(args: argparse.Namespace) -> Model | None:
    """The checked model of ``--model-file``, or None when not given (ValueError: exit 2)."""
    path = getattr(args, "model_file", None)
    if not path:
        return None
    from featherstar.model.modelfile import load_model

    return load_model(path)
