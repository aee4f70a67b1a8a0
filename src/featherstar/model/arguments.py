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


def model_record(model: Model | None) -> dict | None:
    """For JSON and reports: the model file's path and SHA-256 (None without a model file)."""
    if model is None or model.path is None:
        return None
    from featherstar.model.provenance import sha256_file

    return {"path": str(model.path), "sha256": sha256_file(model.path)}


def sim_port_with_model(port: str, model_file: str | None) -> str:
    """``port`` with ``model=FILE`` added when ``model_file`` is given (``rig measure --model-file``).

    Only the twin (a ``sim://`` URL) has a simulated feather; a real port, or a URL that already
    names a model, is refused (ValueError: exit 2) rather than the file silently unused.
    """
    if not model_file:
        return port
    import urllib.parse

    parts = urllib.parse.urlsplit(port)
    if parts.scheme != "sim":
        raise ValueError(f"--model-file sets the feather of the twin (a sim:// port); a real rig's feather is "
                         f"the one on it, got --port {port!r}")
    if "model" in urllib.parse.parse_qs(parts.query, keep_blank_values=True):
        raise ValueError(f"--model-file and the port's model= option both name a model; give one, got --port {port!r}")
    query = "&".join(q for q in (parts.query, urllib.parse.urlencode({"model": str(model_file)})) if q)
    # not urlunsplit: with an empty host it drops the "//" (sim:?rig=1), which no handler opens
    return port.split("?", 1)[0].split("#", 1)[0] + "?" + query
