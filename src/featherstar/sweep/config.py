"""Read a sweep from a TOML file, refusing bad input before anything is simulated.

Layout (every key optional except at least one grid value)::

    [grid]                       # parameter -> list, {start, stop, step} (stop inclusive) or scalar
    width_mm = [15, 20, 25]
    length_mm = {start = 80, stop = 140, step = 20}
    thickness_mm = 0.4           # a scalar fixes a parameter without making it a dimension
    drag = ["flat_plate", "cfd"] # drag models by name (see [drag.NAME])

    [options]
    cycles = 10                  # periods per design
    medium = "water"             # "water", "air" or "vacuum"
    drag = "flat_plate"          # a name, or an inline {cn = 2.0, ct = 0.1} or {csv = "file.csv"}
    servo = false                # true (MG996R-class defaults) or {no_load_speed, stall_torque, bandwidth} SI
    elements = 10
    added_mass = true
    shape = "cosine"             # or "linear"
    samples_per_cycle = 100
    inflow_m_s = 0.0             # stream against the thrust [m/s]: thrust at a cruising speed

    [drag.cfd]                   # a named drag model: {cn, ct} constants or {csv = "..."} table
    csv = "cfd.csv"              # relative to the config file; columns re|velocity_m_s, cn, ct

Unknown keys, empty lists and ranges, and out-of-range values raise ValueError naming the key
and the value.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

from featherstar.design.quantities import RANGES
from featherstar.design.parameters import PARAMETERS, canonical_name
from featherstar.hydro import ConstantDrag, MEDIA, TableDrag
from featherstar.hydro.drag import DragModel
from featherstar.io import read_toml
from featherstar.stroke import ServoModel
from featherstar.sweep.grid import Axis, Grid, paper_grid
from featherstar.sweep.options import DEFAULT_DRAG, SweepOptions

TOP_LEVEL = ("grid", "options", "drag")
OPTION_KEYS = ("cycles", "medium", "drag", "servo", "elements", "added_mass", "shape", "samples_per_cycle",
               "inflow_m_s")
SERVO_KEYS = ("no_load_speed", "stall_torque", "bandwidth")
RANGE_KEYS = ("start", "stop", "step")


@dataclasses.dataclass(frozen=True)
class SweepSpec:
    """A whole sweep: the grid and the options shared by its designs."""

    grid: Grid
    options: SweepOptions
    name: str = "custom"


def paper_spec(**option_overrides: Any) -> SweepSpec:
    """The source's 384-design study at its fidelity (10 cycles, 10 elements, water)."""
    return SweepSpec(paper_grid(), SweepOptions(**option_overrides), name="paper")


def expand_range(key: str, table: dict) -> list[float]:
    """Values of ``{start, stop, step}`` (stop inclusive, to 1e-9 of a step)."""
    unknown = set(table) - set(RANGE_KEYS)
    if unknown:
        raise ValueError(f"grid.{key}: unknown range key(s) {sorted(unknown)}; a range is {{start, stop, step}}")
    missing = [k for k in RANGE_KEYS if k not in table]
    if missing:
        raise ValueError(f"grid.{key}: range needs start, stop and step, missing {missing} in {table!r}")
    start, stop, step = (table[k] for k in RANGE_KEYS)
    for k in RANGE_KEYS:
        v = table[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"grid.{key}.{k} must be a finite number, got {v!r}")
    if step <= 0:
        raise ValueError(f"grid.{key}.step must be > 0, got {step!r}")
    if stop < start:
        raise ValueError(f"grid.{key}: empty range, stop {stop!r} < start {start!r}")
    count = math.floor((stop - start) / step + 1e-9) + 1
    if count > 1_000_000:
        raise ValueError(f"grid.{key}: range has {count} values, more than 1,000,000")
    return [round(start + i * step, 12) for i in range(count)]


def _drag_model(where: str, spec: Any, base: Path) -> DragModel:
    if not isinstance(spec, dict):
        raise ValueError(f"{where} must be a table {{cn, ct}} or {{csv = \"file\"}}, got {spec!r}")
    if "csv" in spec:
        extra = set(spec) - {"csv"}
        if extra:
            raise ValueError(f"{where}: unknown key(s) {sorted(extra)} beside csv")
        path = Path(spec["csv"])
        path = path if path.is_absolute() else base / path
        if not path.is_file():
            raise ValueError(f"{where}.csv: no such file {str(path)!r}")
        return TableDrag.from_csv(path)
    extra = set(spec) - {"cn", "ct"}
    if extra or "cn" not in spec:
        raise ValueError(f"{where}: a constant drag model is {{cn, ct}}, got keys {sorted(spec)}")
    for k in ("cn", "ct"):
        v = spec.get(k, 0.0)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
            raise ValueError(f"{where}.{k} must be a finite number >= 0, got {v!r}")
    return ConstantDrag(cn=float(spec["cn"]), ct=float(spec.get("ct", 0.0)))


def _servo(value: Any) -> ServoModel | None:
    if isinstance(value, bool):
        return ServoModel() if value else None
    if isinstance(value, dict):
        extra = set(value) - set(SERVO_KEYS)
        if extra:
            raise ValueError(f"options.servo: unknown key(s) {sorted(extra)}; known: {', '.join(SERVO_KEYS)}")
        for k, v in value.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise ValueError(f"options.servo.{k} must be a finite number > 0, got {v!r}")
        return ServoModel(**{k: float(v) for k, v in value.items()})
    raise ValueError(f"options.servo must be true, false or a table {{{', '.join(SERVO_KEYS)}}}, got {value!r}")


def _int(where: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ValueError(f"{where} must be an integer >= {minimum}, got {value!r}")
    return value


def parse_options(table: dict, drag_tables: dict, base: Path) -> SweepOptions:
    """SweepOptions from the ``[options]`` and ``[drag.*]`` tables (checked key by key)."""
    unknown = set(table) - set(OPTION_KEYS)
    if unknown:
        bad = sorted(unknown)[0]
        raise ValueError(f"options.{bad}: unknown option {bad!r} = {table[bad]!r}; known: {', '.join(OPTION_KEYS)}")
    if not isinstance(drag_tables, dict):
        raise ValueError(f"[drag] must hold tables [drag.NAME], got {drag_tables!r}")
    drags: dict[str, DragModel] = {}
    for name, spec in drag_tables.items():
        if name == DEFAULT_DRAG:
            raise ValueError(f"drag.{name}: {DEFAULT_DRAG!r} is built in and cannot be redefined")
        drags[name] = _drag_model(f"drag.{name}", spec, base)
    kwargs: dict[str, Any] = {}
    if "cycles" in table:
        kwargs["cycles"] = RANGES["cycles"].check(_int("options.cycles", table["cycles"], 1), "options.cycles")
    if "elements" in table:
        kwargs["elements"] = RANGES["elements"].check(_int("options.elements", table["elements"], 2),
                                                      "options.elements")
    if "samples_per_cycle" in table:
        kwargs["samples_per_cycle"] = _int("options.samples_per_cycle", table["samples_per_cycle"], 4)
    if "inflow_m_s" in table:
        u = table["inflow_m_s"]
        if isinstance(u, bool) or not isinstance(u, (int, float)):
            raise ValueError(f"options.inflow_m_s must be a number [m/s], got {u!r}")
        kwargs["inflow"] = RANGES["inflow_m_s"].check(float(u), "options.inflow_m_s")
    if "medium" in table:
        m = table["medium"]
        if m not in MEDIA:
            raise ValueError(f"options.medium must be one of {sorted(MEDIA)}, got {m!r}")
        kwargs["medium"] = MEDIA[m]
    if "drag" in table:
        d = table["drag"]
        if isinstance(d, str):
            if d != DEFAULT_DRAG and d not in drags:
                raise ValueError(f"options.drag: drag model {d!r} is not defined; defined: "
                                 f"{', '.join([DEFAULT_DRAG, *drags])}")
            kwargs["drag"] = d
        else:
            drags["options"] = _drag_model("options.drag", d, base)
            kwargs["drag"] = "options"
    if "servo" in table:
        kwargs["servo"] = _servo(table["servo"])
    for flag in ("added_mass",):
        if flag in table:
            if not isinstance(table[flag], bool):
                raise ValueError(f"options.{flag} must be true or false, got {table[flag]!r}")
            kwargs[flag] = table[flag]
    if "shape" in table:
        if table["shape"] not in ("cosine", "linear"):
            raise ValueError(f"options.shape must be 'cosine' or 'linear', got {table['shape']!r}")
        kwargs["shape"] = table["shape"]
    return SweepOptions(drags=tuple(drags.items()), **kwargs)


def parse_grid(table: dict, options: SweepOptions) -> Grid:
    """Grid from the ``[grid]`` table (lists, ranges, scalars), each value checked."""
    if not isinstance(table, dict) or not table:
        raise ValueError("[grid] must be a table with at least one parameter, got " + repr(table))
    axes, fixed = [], []
    for key, spec in table.items():
        name = canonical_name(key, f"grid.{key}")
        where = f"grid.{key}"
        if isinstance(spec, dict):
            values = expand_range(key, spec)
        elif isinstance(spec, list):
            if not spec:
                raise ValueError(f"{where}: empty list of values")
            values = spec
        else:
            fixed.append((name, PARAMETERS[name].validate(spec, where)))
            continue
        values = [PARAMETERS[name].validate(v, where) for v in values]
        axes.append(Axis(name, tuple(values)))
    for name, value in fixed + [(a.name, v) for a in axes for v in a.values]:
        if name == "drag":
            options.drag_model(value)
    if not axes:
        raise ValueError("[grid] sweeps nothing: give at least one parameter a list or a range")
    return Grid(tuple(axes), tuple(fixed))


def load_config(path: str | Path) -> SweepSpec:
    """Parse and check a sweep TOML file; ValueError (naming key and value) on any bad input."""
    path = Path(path)
    doc = read_toml(path, "sweep config")
    unknown = set(doc) - set(TOP_LEVEL)
    if unknown:
        bad = sorted(unknown)[0]
        raise ValueError(f"{path}: unknown table or key {bad!r} = {doc[bad]!r}; known: {', '.join(TOP_LEVEL)}")
    if "grid" not in doc:
        raise ValueError(f"{path}: needs a [grid] table")
    options = parse_options(doc.get("options", {}), doc.get("drag", {}), path.parent)
    grid = parse_grid(doc["grid"], options)
    return SweepSpec(grid, options, name=path.stem)
