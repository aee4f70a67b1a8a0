"""The key of a design: SHA-256 of a canonical JSON of everything that decides its simulation.

The canonical form holds the model version (``featherstar.feather.MODEL_VERSION``), every field of
the FeatherParams and the Stroke, and every field of the SimulationOptions (the medium, the drag
model with its coefficients or table, the servo model, cycles, samples per cycle, time-step
scale, gravity). Floats are written with ``repr`` (exact round trip), keys sorted, no
whitespace, so equal inputs give equal keys on any machine and any run. A change to the model
that changes results bumps MODEL_VERSION, which changes every key. The key depends on nothing
else: how a consumer reduces a simulation (the sweep's store rows) is versioned by that consumer.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from typing import Any

import numpy as np

from featherstar.feather import MODEL_VERSION, FeatherParams, SimulationOptions
from featherstar.hydro import default_drag
from featherstar.stroke import Stroke


def _plain(obj: Any) -> Any:
    """A JSON-able form of dataclasses, tuples, arrays and numbers (type names kept)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        out = {"type": type(obj).__name__}
        for f in dataclasses.fields(obj):
            out[f.name] = _plain(getattr(obj, f.name))
        return out
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [_plain(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj)
    if obj is None or isinstance(obj, str):
        return obj
    raise TypeError(f"cannot key a {type(obj).__name__}: {obj!r}")


#: FeatherParams fields added after stores existed (the calibration multipliers of
#: ``featherstar.model``): keyed only when they differ from their default, so that keys of designs
#: that do not use them stay what they were (and stored results stay valid).
KEYED_WHEN_SET = {"added_mass_coefficient": 1.0, "drag_scale": 1.0}
#: SimulationOptions fields added after stores existed, keyed the same way (the stream speed:
#: still-water designs keep their keys).
OPTIONS_KEYED_WHEN_SET = {"inflow": 0.0}


def canonical_design(feather: FeatherParams, stroke: Stroke, options: SimulationOptions) -> str:
    """Canonical JSON text of one design and its simulation options."""
    opts = dataclasses.replace(options, drag=options.drag or default_drag())
    plain_feather = _plain(feather)
    for name, default in KEYED_WHEN_SET.items():
        if plain_feather.get(name) == default:
            del plain_feather[name]
    plain_options = _plain(opts)
    for name, default in OPTIONS_KEYED_WHEN_SET.items():
        if plain_options.get(name) == default:
            del plain_options[name]
    doc = {"model_version": MODEL_VERSION, "feather": plain_feather, "stroke": _plain(stroke),
           "options": plain_options}
    return json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=False)


def design_key(feather: FeatherParams, stroke: Stroke, options: SimulationOptions) -> str:
    """64 hex digits: SHA-256 of ``canonical_design``."""
    return hashlib.sha256(canonical_design(feather, stroke, options).encode("utf-8")).hexdigest()
