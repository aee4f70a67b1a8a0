"""Read a sweep's Dataset: the best design, controllers ranked across geometries, geometries ranked.

A *geometry* is a combination of the swept feather parameters (width, length, thickness,
modulus, elements) and the drag model; a *controller* is a combination of the swept stroke
parameters (rise, fall, hold, amplitude), as in the source's study (32 geometries x 12
controllers). Thrusts are ``mean_thrust`` [N] (last cycle); diverged designs (NaN) are skipped.

A posterior sweep's Dataset (``featherstar.sweep.posterior``) has a ``draw`` dimension; every
function here reads it through ``design_view``: each design's results averaged over the draws
(``mean_thrust`` is then the posterior mean, ``thrust_mean``), so "best" means best in expectation.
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


def design_view(ds: xr.Dataset) -> xr.Dataset:
    """``ds`` itself, or for a posterior sweep (a ``draw`` dimension) the Dataset of expected results:
    every float result averaged over the draws (NaN when a draw diverged), ``periodic`` true when it
    is in every draw, ``diverged`` when it is in any; coordinates along ``draw`` dropped; the
    summaries (``thrust_std``, ``p_best``, ``rank_mean``) kept."""
    if "draw" not in ds.dims:
        return ds
    out = {}
    for name, da in ds.data_vars.items():
        if "draw" not in da.dims:
            out[name] = da
        elif da.dtype == bool:
            out[name] = (da.any("draw") if name == "diverged" else da.all("draw")).assign_attrs(da.attrs)
        else:  # as thrust_mean: the first draw plus the mean deviation (equal draws give their value)
            first = da.isel(draw=0, drop=True)
            out[name] = (first + (da - first).mean("draw", skipna=False)).assign_attrs(da.attrs)
    drop = [str(c) for c in ds.coords if "draw" in ds[c].dims]
    return xr.Dataset(out, attrs=ds.attrs).drop_vars(drop, errors="ignore")


def controller_dims(ds: xr.Dataset) -> list[str]:
    """Swept dimensions that belong to the controller (stroke)."""
    return [d for d in ds.mean_thrust.dims if d in CONTROLLER]


def geometry_dims(ds: xr.Dataset) -> list[str]:
    """Swept dimensions that belong to the geometry (everything but the stroke)."""
    return [d for d in ds.mean_thrust.dims if d not in CONTROLLER and d != "draw"]


def _value(v: Any) -> Any:
    return v.item() if hasattr(v, "item") else v


def point_values(ds: xr.Dataset, sel: dict[str, Any]) -> dict[str, Any]:
    """Every parameter's value (edge units) at the selection ``sel`` (dims -> values)."""
    out = {k: _value(v) for k, v in sel.items()}
    out.update({str(name): _value(c.values) for name, c in ds.coords.items() if c.ndim == 0 and name not in out})
    return out


def best_design(ds: xr.Dataset, variable: str = "mean_thrust") -> dict[str, Any]:
    """The design of largest ``variable``: its parameters, ``mean_thrust_N`` and ``periodic``; for
    a posterior sweep (``design_view``: largest posterior mean) also ``thrust_std_N`` and ``p_best``."""
    ds = design_view(ds)
    da = ds[variable]
    if not np.isfinite(da.values).any():
        raise ValueError("no design of the sweep has a finite thrust (all diverged)")
    flat = int(np.nanargmax(da.values))
    idx = np.unravel_index(flat, da.shape)
    sel = {str(d): ds[d].values[i] for d, i in zip(da.dims, idx)}
    out = point_values(ds, sel)
    out["mean_thrust_N"] = float(da.values[idx])
    out["periodic"] = bool(ds.periodic.values[idx])
    if "p_best" in ds:
        out["thrust_std_N"] = float(ds.thrust_std.values[idx])
        out["p_best"] = float(ds.p_best.values[idx])
    return out


def _combos(ds: xr.Dataset, dims: list[str]) -> list[dict[str, Any]]:
    return [dict(zip(dims, vals)) for vals in itertools.product(*(ds[d].values.tolist() for d in dims))]


def controller_stats(ds: xr.Dataset) -> list[dict[str, Any]]:
    """Per controller, thrust across geometries: mean, std, min, max [N]; best first (rank 1)."""
    ds = design_view(ds)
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
    ds = design_view(ds)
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
