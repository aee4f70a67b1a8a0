"""``Model``: a model file loaded and checked, applied to FeatherParams, SimulationOptions and
BodyParams, and saved.

A model file (TOML)::

    schema = "featherstar-model-1"
    [feather]                     # each value bare, or {value, source, std, data, fitted_at, note}
    modulus_gpa = {value = 1.9, source = "fitted", std = 0.02, data = [{path = "a.nc", sha256 = "..."}]}
    density_kg_m3 = 905
    drag_scale = 1.3
    added_mass_coefficient = 1.0
    [drag]                        # model = flat_plate | constant {cn, ct} | table {csv or re/velocity_m_s, cn, ct}
    model = "constant"
    cn = 2.0
    ct = 0.05
    [body]                        # 6-vectors (surge, sway, heave, roll, pitch, yaw), SI, >= 0
    linear_damping = [0.1, 0.1, 0.1, 0.0, 0.0, 0.0]
    [posterior]                   # optional samples, edge units: names = [...], samples = [[...], ...]
    [fit]                         # optional summary of the fit that made the file (kept as written)

Unknown tables or keys, non-finite values and values outside ``schema``'s ranges are refused
with ValueError naming the key and the value. Keys not given leave the command's value alone.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from featherstar.io import read_toml, write_text_atomic
from featherstar.model import schema
from featherstar.model.provenance import SOURCES, DataRef, Provenance

_VALUE_KEYS = {"value", "source", "std", "data", "fitted_at", "note"}


@dataclasses.dataclass(frozen=True, eq=False)
class Model:
    """A checked model file.

    Attributes:
        feather: {key of schema.FEATHER_KEYS: (value in the key's unit, Provenance)}.
        drag: the drag model (featherstar.hydro DragModel) or None (the command's own).
        drag_spec: the ``[drag]`` table as written (for saving), or None.
        body: {key of schema.BODY_KEYS: ((6,) values SI, Provenance)}.
        posterior_names: names (feather keys) of the posterior's columns; () when none.
        posterior: (samples, len(names)) values in the keys' units, or None.
        fit: the ``[fit]`` summary table, kept as written.
        path: the file it came from, or None.
    """

    feather: dict[str, tuple[float, Provenance]] = dataclasses.field(default_factory=dict)
    drag: Any = None
    drag_spec: dict | None = None
    body: dict[str, tuple[tuple[float, ...], Provenance]] = dataclasses.field(default_factory=dict)
    posterior_names: tuple[str, ...] = ()
    posterior: np.ndarray | None = None
    fit: dict = dataclasses.field(default_factory=dict)
    path: str | None = None

    def _identity(self) -> str:
        import json

        return json.dumps(self.to_dict(), sort_keys=True, default=str)

    def __eq__(self, other: object) -> bool:
        """Equal when the content (what ``save_model`` writes) is; the path does not count."""
        return isinstance(other, Model) and self._identity() == other._identity()

    def __hash__(self) -> int:
        """By content, so a Model can key a cache (the swim's feather-thrust cache)."""
        return hash(self._identity())

    def value(self, key: str, default: float | None = None) -> float | None:
        """The value of feather key ``key`` in its unit, or ``default`` when the file does not set it."""
        return self.feather[key][0] if key in self.feather else default

    def apply_feather(self, feather):
        """``feather`` (FeatherParams) with the file's feather values in SI."""
        changes = {schema.FEATHER_KEYS[k].field: v * schema.FEATHER_KEYS[k].to_si for k, (v, _) in self.feather.items()}
        return dataclasses.replace(feather, **changes) if changes else feather

    def apply_options(self, options):
        """``options`` (SimulationOptions) with the file's drag model, if it has one."""
        return dataclasses.replace(options, drag=self.drag) if self.drag is not None else options

    def apply_body(self, body):
        """``body`` (featherstar.robot.body.BodyParams) with the file's body vectors."""
        changes = {k: v for k, (v, _) in self.body.items()}
        return dataclasses.replace(body, **changes) if changes else body

    def to_dict(self) -> dict[str, Any]:
        """The file's content as a TOML-able dict (what ``save_model`` writes)."""
        doc: dict[str, Any] = {"schema": schema.SCHEMA}
        if self.feather:
            doc["feather"] = {k: {"value": float(v), **p.to_dict()} for k, (v, p) in self.feather.items()}
        if self.drag_spec:
            doc["drag"] = dict(self.drag_spec)
        if self.body:
            doc["body"] = {k: {"value": [float(x) for x in v], **p.to_dict()} for k, (v, p) in self.body.items()}
        if self.posterior is not None:
            doc["posterior"] = {"names": list(self.posterior_names),
                                "samples": [[float(x) for x in row] for row in self.posterior]}
        if self.fit:
            doc["fit"] = dict(self.fit)
        return doc

    def summary(self) -> dict[str, Any]:
        """For JSON: the values with their provenance, and the file."""
        out = self.to_dict()
        out.pop("posterior", None)
        if self.posterior is not None:
            out["posterior_samples"] = int(len(self.posterior))
        out["path"] = self.path
        return out


def _where(path: str | None) -> str:
    return f"model file {path!r}" if path else "model"


def _provenance(entry: dict, where: str) -> Provenance:
    source = entry.get("source", "user")
    if source not in SOURCES:
        raise ValueError(f"{where}: source must be one of {', '.join(SOURCES)}, got {source!r}")
    std = entry.get("std")
    if std is not None and (isinstance(std, bool) or not isinstance(std, (int, float)) or not math.isfinite(std)
                            or std < 0):
        raise ValueError(f"{where}: std must be a finite number >= 0, got {std!r}")
    data = entry.get("data", [])
    if not isinstance(data, list):
        raise ValueError(f"{where}: data must be a list of {{path, sha256}} tables, got {data!r}")
    refs = []
    for d in data:
        if not isinstance(d, dict) or set(d) != {"path", "sha256"} or len(str(d["sha256"])) != 64:
            raise ValueError(f"{where}: each data entry needs path and a 64-digit sha256, got {d!r}")
        refs.append(DataRef(str(d["path"]), str(d["sha256"])))
    return Provenance(source, None if std is None else float(std), tuple(refs), entry.get("fitted_at"),
                      str(entry.get("note", "")))


def _entry(raw: Any, where: str) -> tuple[Any, Provenance]:
    if isinstance(raw, dict):
        unknown = set(raw) - _VALUE_KEYS
        if unknown:
            raise ValueError(f"{where}: unknown keys {sorted(unknown)}; known: {sorted(_VALUE_KEYS)}")
        if "value" not in raw:
            raise ValueError(f"{where}: needs a value")
        return raw["value"], _provenance(raw, where)
    return raw, Provenance()


def _number(v: Any, where: str, low: float, high: float) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValueError(f"{where} must be a finite number, got {v!r}")
    if not low <= v <= high:
        raise ValueError(f"{where} must be in [{low:g}, {high:g}], got {v!r}")
    return float(v)


def _drag(spec: Any, base: Path | None, where: str):
    from featherstar.hydro.drag import ConstantDrag, FlatPlateDrag, TableDrag

    if not isinstance(spec, dict):
        raise ValueError(f"{where}: [drag] must be a table, got {spec!r}")
    model = spec.get("model")
    extra = {"source", "note"}
    allowed = {"flat_plate": {"model"}, "constant": {"model", "cn", "ct"},
               "table": {"model", "csv", "re", "velocity_m_s", "cn", "ct"}}
    if model not in allowed:
        raise ValueError(f"{where}: drag.model must be one of {', '.join(schema.DRAG_MODELS)}, got {model!r}")
    unknown = set(spec) - allowed[model] - extra
    if unknown:
        raise ValueError(f"{where}: unknown [drag] keys {sorted(unknown)} for model {model!r}")
    if model == "flat_plate":
        return FlatPlateDrag()
    if model == "constant":
        return ConstantDrag(_number(spec.get("cn", 2.0), f"{where}: drag.cn", 0.0, 100.0),
                            _number(spec.get("ct", 0.0), f"{where}: drag.ct", 0.0, 100.0))
    if "csv" in spec:
        csv = Path(spec["csv"])
        if not csv.is_absolute() and base is not None:
            csv = base / csv
        if not csv.is_file():
            raise ValueError(f"{where}: drag.csv {str(csv)!r} does not exist")
        return TableDrag.from_csv(csv)
    by = "re" if "re" in spec else "velocity" if "velocity_m_s" in spec else None
    if by is None or "cn" not in spec:
        raise ValueError(f"{where}: a drag table needs csv, or re (or velocity_m_s) and cn lists")
    x = spec["re"] if by == "re" else spec["velocity_m_s"]
    cn = spec["cn"]
    return TableDrag(tuple(x), tuple(cn), tuple(spec.get("ct", [0.0] * len(cn))), by)


def model_from_dict(doc: dict, path: str | None = None) -> Model:
    """A checked Model from a parsed model file (``path`` for messages and relative drag tables)."""
    where = _where(path)
    unknown = set(doc) - set(schema.TABLES)
    if unknown:
        raise ValueError(f"{where}: unknown tables or keys {sorted(unknown)}; known: {', '.join(schema.TABLES)}")
    if doc.get("schema", schema.SCHEMA) != schema.SCHEMA:
        raise ValueError(f"{where}: schema must be {schema.SCHEMA!r}, got {doc.get('schema')!r}")
    feather: dict[str, tuple[float, Provenance]] = {}
    for key, raw in (doc.get("feather") or {}).items():
        if key not in schema.FEATHER_KEYS:
            raise ValueError(f"{where}: unknown [feather] key {key!r}; known: {', '.join(schema.FEATHER_KEYS)}")
        k = schema.FEATHER_KEYS[key]
        value, prov = _entry(raw, f"{where}: feather.{key}")
        feather[key] = (_number(value, f"{where}: feather.{key}", k.low, k.high), prov)
    body: dict[str, tuple[tuple[float, ...], Provenance]] = {}
    for key, raw in (doc.get("body") or {}).items():
        if key not in schema.BODY_KEYS:
            raise ValueError(f"{where}: unknown [body] key {key!r}; known: {', '.join(schema.BODY_KEYS)}")
        value, prov = _entry(raw, f"{where}: body.{key}")
        if not isinstance(value, list) or len(value) != 6:
            raise ValueError(f"{where}: body.{key} must be 6 numbers (surge, sway, heave, roll, pitch, yaw), "
                             f"got {value!r}")
        body[key] = (tuple(_number(v, f"{where}: body.{key}[{i + 1}]", 0.0, schema.BODY_HIGH)
                           for i, v in enumerate(value)), prov)
    base = Path(path).parent if path else None
    drag_spec = doc.get("drag")
    drag = _drag(drag_spec, base, where) if drag_spec is not None else None
    names: tuple[str, ...] = ()
    samples = None
    if "posterior" in doc:
        post = doc["posterior"]
        names = tuple(post.get("names", ()))
        for n in names:
            if n not in schema.FEATHER_KEYS:
                raise ValueError(f"{where}: posterior name {n!r} is not a [feather] key")
        rows = post.get("samples", [])
        if not isinstance(rows, list) or any(not isinstance(r, list) or len(r) != len(names) for r in rows):
            raise ValueError(f"{where}: posterior.samples must be rows of {len(names)} values (one per name "
                             f"{list(names)}), each the same length")
        try:
            samples = np.asarray(rows, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{where}: posterior.samples must be numbers") from None
        if samples.ndim != 2 or samples.shape[1] != len(names) or len(samples) == 0 \
                or not np.all(np.isfinite(samples)):
            raise ValueError(f"{where}: posterior.samples must be finite rows of {len(names)} values")
        for j, n in enumerate(names):           # the [feather] key's units and plausible range
            k = schema.FEATHER_KEYS[n]
            rows_out = np.flatnonzero((samples[:, j] < k.low) | (samples[:, j] > k.high))
            if len(rows_out):
                i = int(rows_out[0])
                raise ValueError(f"{where}: posterior row {i + 1}: {n} must be in [{k.low:g}, {k.high:g}] like "
                                 f"feather.{n} (in its unit, not SI), got {float(samples[i, j])!r}")
    fit = doc.get("fit", {})
    if not isinstance(fit, dict):
        raise ValueError(f"{where}: [fit] must be a table")
    return Model(feather, drag, drag_spec, body, names, samples, fit, path)


def _plain(v: Any) -> Any:
    """``v`` with numpy scalars as Python numbers; a non-finite number refused (TOML would keep a nan)."""
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if hasattr(v, "item") and not isinstance(v, (str, bytes)):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        raise ValueError(f"a model file cannot hold the non-finite number {v!r}")
    return v


def load_model(path: str | Path) -> Model:
    """Read and check a model file (ValueError naming the file, the key and the value); an empty
    file is refused (it would silently mean "no model")."""
    doc = read_toml(path, "model file")
    if not doc:
        raise ValueError(f"model file {str(path)!r} sets nothing: expected a [feather], [drag], [body] or "
                         "[posterior] table (docs/calibrate.md)")
    return model_from_dict(doc, str(path))


def save_model(model: Model, path: str | Path) -> Path:
    """Write ``model`` as TOML atomically; the text is checked by reading it back first."""
    import tomllib

    import tomli_w

    text = tomli_w.dumps(_plain(model.to_dict()))

    model_from_dict(tomllib.loads(text), str(path))
    return write_text_atomic(path, text)


def check_against_grid(model: Model, swept: tuple[str, ...] | list[str]) -> None:
    """Refuse a model file that sets what a grid or search varies (the file would silently win)."""
    clash = [k for k in swept if k in model.feather or (k == "drag" and model.drag is not None)]
    if clash:
        raise ValueError(f"{_where(model.path)} sets {', '.join(clash)}, which the grid varies; "
                         f"remove it from the model file or from the grid")
