"""Read a sweep's Dataset: the best design, controllers ranked across geometries, geometries ranked.

A *geometry* is a combination of the swept feather parameters (width, length, thickness,
modulus, elements) and the drag model; a *controller* is a combination of the swept stroke
parameters (rise, fall, hold, amplitude), as in the source's study (32 geometries x 12
controllers). Thrusts are ``mean_thrust`` [N] (last cycle); diverged designs (NaN) are skipped.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
import xarray as xr

from featherstar import constants
from featherstar.design.parameters import CONTROLLER


def controller_label(values: dict[str, Any]) -> str:
    """``[rise, fall, hold]`` in seconds as the source writes a controller (amplitude if not 40)."""
    text = "[" + ", ".join(f"{values[k]:g}" if k in values else "?" for k in ("rise_s", "fall_s", "hold_s")) + "]"
    amp = values.get("amplitude_deg", constants.MAX_STROKE_AMPLITUDE_DEG)
    if amp != constants.MAX_STROKE_AMPLITUDE_DEG:
        text += f" @{amp:g} deg"
    return text


def controller_dims(ds: xr.Dataset) -> list[str]:
    """Swept dimensions that belong to the controller (stroke)."""
    return [d for d in ds.mean_thrust.dims if d in CONTROLLER]


def geometry_dims(ds: xr.Dataset) -> list[str]:
    """Swept dimensions that belong to the geometry (everything but the stroke)."""
    return [d for d in ds.mean_thrust.dims if d not in CONTROLLER]


def _value(v: Any) -> Any:
    return v.item() if hasattr(v, "item") else v


def point_values(ds: xr.Dataset, sel: dict[str, Any]) -> dict[str, Any]:
    """Every parameter's value (edge units) at the selection ``sel`` (dims -> values)."""
    out = {k: _value(v) for k, v in sel.items()}
    out.update({str(name): _value(c.values) for name, c in ds.coords.items() if c.ndim == 0 and name not in out})
    return out


def best_design(ds: xr.Dataset, variable: str = "mean_thrust") -> dict[str, Any]:
    """The design of largest ``variable``: its parameters, ``mean_thrust_N`` and ``periodic``."""
    da = ds[variable]
    if not np.isfinite(da.values).any():
        raise ValueError("no design of the sweep has a finite thrust (all diverged)")
    flat = int(np.nanargmax(da.values))
    idx = np.unravel_index(flat, da.shape)
    sel = {str(d): ds[d].values[i] for d, i in zip(da.dims, idx)}
    out = point_values(ds, sel)
    out["mean_thrust_N"] = float(da.values[idx])
    out["periodic"] = bool(ds.periodic.values[idx])
    return out


def _combos(ds: xr.Dataset, dims: list[str]) -> list[dict[str, Any]]:
    return [dict(zip(dims, vals)) for vals in itertools.product(*(ds[d].values.tolist() for d in dims))]


def controller_stats(ds: xr.Dataset) -> list[dict[str, Any]]:
    """Per controller, thrust across geometries: mean, std, min, max [N]; best first (rank 1)."""
    rows = []
    for combo in _combos(ds, controller_dims(ds)):
        vals = ds.mean_thrust.sel(combo).values.ravel() if combo else ds.mean_thrust.values.ravel()
        vals = vals[np.isfinite(vals)]
        full = point_values(ds, combo)
        row = {k: full[k] for k in CONTROLLER if k in full}
        row.update(label=controller_label(full), geometries=int(vals.size),
                   mean_N=float(vals.mean()) if vals.size else math.nan,
                   std_N=float(vals.std()) if vals.size else math.nan,
                   min_N=float(vals.min()) if vals.size else math.nan,
                   max_N=float(vals.max()) if vals.size else math.nan)
        rows.append(row)
    rows.sort(key=lambda r: -r["mean_N"] if math.isfinite(r["mean_N"]) else math.inf)
    for i, r in enumerate(rows, 1):
        r["rank"] = i
    return rows


def geometry_ranking(ds: xr.Dataset) -> list[dict[str, Any]]:
    """Per geometry, its best thrust across controllers [N] and that controller; best first."""
    rows = []
    for combo in _combos(ds, geometry_dims(ds)):
        da = ds.mean_thrust.sel(combo) if combo else ds.mean_thrust
        vals = np.asarray(da.values)
        if not np.isfinite(vals).any():
            continue
        idx = np.unravel_index(int(np.nanargmax(vals)), vals.shape)
        csel = {d: ds[d].values[i] for d, i in zip(da.dims, idx)}
        full = point_values(ds, combo | csel)
        row = {k: _value(v) for k, v in combo.items()}
        row.update(best_thrust_N=float(vals[idx]), best_controller=controller_label(full),
                   mean_thrust_N=float(np.nanmean(vals)))
        rows.append(row)
    rows.sort(key=lambda r: -r["best_thrust_N"])
    for i, r in enumerate(rows, 1):
        r["rank"] = i
    return rows
