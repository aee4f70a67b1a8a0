"""The physical model as data: a TOML model file that overrides the feather's and the body's
physical parameters (modulus, density, thickness, drag law and its scale, added-mass coefficient,
structural damping, the body's damping and added mass), with where each value came from.

Layout: ``schema`` (the keys, their units and physical ranges), ``provenance`` (sources, data
files with SHA-256), ``modelfile`` (``Model``: load, validate, apply, save; written with
``tomli_w``). ``--model-file FILE`` on every simulating command goes through ``load_model``.
"""

from __future__ import annotations

import importlib

__all__ = ["DataRef", "Model", "Provenance", "load_model", "save_model", "sha256_file"]
_HOME = {"Model": "modelfile", "load_model": "modelfile", "save_model": "modelfile", "DataRef": "provenance",
         "Provenance": "provenance", "sha256_file": "provenance"}


def __getattr__(name: str):
    # Lazy, so that ``featherstar --help`` (which imports featherstar.model.arguments) needs no numpy.
    if name in _HOME:
        return getattr(importlib.import_module(f"featherstar.model.{_HOME[name]}"), name)
    raise AttributeError(f"module 'featherstar.model' has no attribute {name!r}")
