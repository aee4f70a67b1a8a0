"""Robot description files (TOML) and the built-in presets.

A robot file has top-level ``name`` and ``reference_arm_m``, a ``[body]`` table and one
``[[layer]]`` table per ring; see ``presets/paper.toml`` for every key. Units are in the key
names (``_m``, ``_mm``, ``_deg``, ``_kg``, ``_N``, ``_s``); inside, everything is SI. Unknown keys
are refused by name, so a typo never silently falls back to a default.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from featherstar.design.parameters import PARAMETERS
from featherstar.io import read_toml
from featherstar.robot.body import BodyParams
from featherstar.robot.layout import Layer, Robot, Slot
from featherstar.stroke import Stroke

PRESET_DIR = Path(__file__).parent / "presets"

_TOP_KEYS = {"name", "reference_arm_m", "body", "layer"}
_BODY_KEYS = {"mass_kg", "inertia_kg_m2", "displaced_water_kg", "added_mass", "linear_damping",
              "quadratic_damping", "buoyancy_centre_m"}
_LAYER_KEYS = {"name", "height_m", "radius_m", "thrust_N", "feather_mass_kg", "feather", "stroke", "slots"}
_FEATHER_KEYS = {"width_mm", "length_mm"}
_STROKE_KEYS = {"rise_s", "fall_s", "hold_s", "amplitude_deg", "shape"}
_SLOT_KEYS = {"angle_deg", "radius_m", "height_m", "direction"}


def presets() -> list[str]:
    """Names of the built-in robot presets."""
    return sorted(p.stem for p in PRESET_DIR.glob("*.toml"))


def _check_keys(table: Any, allowed: set[str], where: str, source: str) -> dict:
    if not isinstance(table, dict):
        raise ValueError(f"{where} of {source} must be a table, got {table!r}")
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ValueError(f"unknown key {unknown[0]!r} in {where} of {source}; allowed: {sorted(allowed)}")
    return table


def _need(table: dict, key: str, where: str, source: str) -> Any:
    if key not in table:
        raise ValueError(f"missing key {key!r} in {where} of {source}")
    return table[key]


_MISSING = object()


def _num(table: dict, key: str, where: str, source: str, default: Any = _MISSING) -> Any:
    """``table[key]`` (or ``default``) checked to be a number; range checks are the dataclasses'."""
    value = table.get(key, default)
    if value is _MISSING:
        raise ValueError(f"missing key {key!r} in {where} of {source}")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{key} in {where} of {source} must be a number, got {value!r}")
    return value


def _vec(table: dict, key: str, n: int, where: str, source: str, default: Any = _MISSING) -> tuple:
    """``table[key]`` (or ``default``) checked to be a list of ``n`` numbers."""
    value = table.get(key, default)
    if value is _MISSING:
        raise ValueError(f"missing key {key!r} in {where} of {source}")
    if (not isinstance(value, (list, tuple)) or len(value) != n
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)):
        raise ValueError(f"{key} in {where} of {source} must be a list of {n} numbers, got {value!r}")
    return tuple(value)


def robot_from_dict(data: dict, source: str = "robot description") -> Robot:
    """Build a Robot from a parsed description (the TOML's dict)."""
    _check_keys(data, _TOP_KEYS, "the top level", source)
    b = _check_keys(_need(data, "body", "the top level", source), _BODY_KEYS, "[body]", source)
    w = "[body]"
    mass = _num(b, "mass_kg", w, source)
    body = BodyParams(
        mass=mass,
        inertia=_vec(b, "inertia_kg_m2", 3, w, source),
        displaced_water_mass=_num(b, "displaced_water_kg", w, source, mass),
        added_mass=_vec(b, "added_mass", 6, w, source, (0.0,) * 6),
        linear_damping=_vec(b, "linear_damping", 6, w, source, (0.0,) * 6),
        quadratic_damping=_vec(b, "quadratic_damping", 6, w, source, (0.0,) * 6),
        buoyancy_centre=_vec(b, "buoyancy_centre_m", 3, w, source, (0.0, 0.0, 0.0)),
    )
    raw_layers = _need(data, "layer", "the top level", source)
    if not isinstance(raw_layers, list) or not raw_layers:
        raise ValueError(f"{source} needs at least one [[layer]] table, got {raw_layers!r}")
    layers = [_layer(raw, j, source) for j, raw in enumerate(raw_layers)]
    return Robot(body=body, layers=tuple(layers), name=str(data.get("name", Path(source).stem)),
                 reference_arm=float(_num(data, "reference_arm_m", "the top level", source, 0.0)))


def _layer(raw: Any, j: int, source: str) -> Layer:
    where = f"[[layer]] {j + 1}"
    raw = _check_keys(raw, _LAYER_KEYS, where, source)
    height = float(_num(raw, "height_m", where, source, 0.0))
    radius = _num(raw, "radius_m", where, source, None) if "radius_m" in raw else None
    fw, sw_ = f"{where} feather", f"{where} stroke"
    feather = _check_keys(raw.get("feather", {}), _FEATHER_KEYS, fw, source)
    st = _check_keys(raw.get("stroke", {}), _STROKE_KEYS, sw_, source)
    p = PARAMETERS  # defaults: p*, in the edge units of the keys
    stroke = Stroke.from_deg(_num(st, "rise_s", sw_, source, p["rise_s"].default),
                             _num(st, "fall_s", sw_, source, p["fall_s"].default),
                             _num(st, "hold_s", sw_, source, p["hold_s"].default),
                             _num(st, "amplitude_deg", sw_, source, 40.0), st.get("shape", "cosine"))
    raw_slots = _need(raw, "slots", where, source)
    if not isinstance(raw_slots, list) or not raw_slots:
        raise ValueError(f"{where} of {source} needs a non-empty list of slots, got {raw_slots!r}")
    slots = []
    for i, s in enumerate(raw_slots):
        sw = f"{where} slot {i + 1}"
        s = _check_keys(s, _SLOT_KEYS, sw, source)
        r = _num(s, "radius_m", sw, source) if "radius_m" in s else radius
        if r is None:
            raise ValueError(f"missing key 'radius_m' in {sw} (or its layer) of {source}")
        slots.append(Slot(angle=math.radians(float(_num(s, "angle_deg", sw, source))), radius=r,
                          height=_num(s, "height_m", sw, source, height),
                          direction=_vec(s, "direction", 3, sw, source, (0.0, 0.0, 1.0))))
    return Layer(slots=tuple(slots), thrust=_num(raw, "thrust_N", where, source, 1.0),
                 feather_width=p["width_mm"].si(_num(feather, "width_mm", fw, source, p["width_mm"].default)),
                 feather_length=p["length_mm"].si(_num(feather, "length_mm", fw, source, p["length_mm"].default)),
                 stroke=stroke, feather_mass=_num(raw, "feather_mass_kg", where, source, 0.0),
                 name=str(raw.get("name", f"layer {j + 1}")))


def load_robot(path_or_preset: str | Path = "paper") -> Robot:
    """Load a robot from a TOML file, or a preset by name (``paper``)."""
    text = str(path_or_preset)
    path = Path(text)
    if not path.suffix and (PRESET_DIR / f"{text}.toml").exists():
        path = PRESET_DIR / f"{text}.toml"
    if not path.exists():
        raise ValueError(f"robot {text!r} is neither a file nor a preset (presets: {presets()})")
    return robot_from_dict(read_toml(path, "robot file"), source=path.name)


def paper_robot() -> Robot:
    """The built-in ``paper`` preset: the source's two-layer, six-slot robot."""
    return load_robot("paper")


def single_ring(robot: Robot, layer: int = 1) -> Robot:
    """The robot with only layer number ``layer`` (1-based), e.g. the source's Figure 9 single ring."""
    import dataclasses

    ring = robot.layers[robot.layer_position(layer)]
    return dataclasses.replace(robot, layers=(ring,), name=f"{robot.name}-ring{layer}")


def regular_robot(n_layers: int, n_slots: int, radius: float = 0.06, body: BodyParams | None = None,
                  thrusts=None, offset_deg: float = 0.0) -> Robot:
    """A robot with ``n_layers`` rings of ``n_slots`` evenly spaced slots (numbered anticlockwise).

    ``offset_deg`` turns layer j by j * offset_deg, so layers need not line up. For tests and
    scaling studies (e.g. 6 layers x 12 slots).
    """
    if body is None:
        body = paper_robot().body
    thrusts = [1.0] * n_layers if thrusts is None else list(thrusts)
    layers = []
    for j in range(n_layers):
        slots = tuple(Slot(angle=2 * math.pi * i / n_slots + math.radians(offset_deg * j), radius=radius,
                           height=0.03 * (j - (n_layers - 1) / 2)) for i in range(n_slots))
        layers.append(Layer(slots=slots, thrust=thrusts[j], name=f"layer {j + 1}"))
    return Robot(body=body, layers=tuple(layers), name=f"regular-{n_layers}x{n_slots}", reference_arm=radius)
