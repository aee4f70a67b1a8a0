"""Assemble a sweep's xarray Dataset from the store, and save it atomically.

Dimensions are the swept parameters in grid order (edge names with units: ``width_mm``,
``length_mm``, ``rise_s``, ``fall_s``, ``hold_s``, ...), plus ``cycle`` for the per-cycle means;
parameters held fixed are scalar coordinates. Variables (per design): the row's results
(``schema.RESULTS``: mean_thrust [N] of the last cycle, periodic, peak_force [N], peak_thrust [N],
servo_power [W], peak_torque [N m], reach), ``schema.PER_CYCLE`` (..., cycle) [N], and diverged
(bool: the simulation blew up; its results are NaN), each with its units and long name.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Iterable

import numpy as np
import xarray as xr

from featherstar.design.parameters import PARAMETERS
from featherstar.feather import MODEL_VERSION
from featherstar.sweep.config import SweepSpec
from featherstar.sweep.runner import grid_keys
from featherstar.sweep.schema import PER_CYCLE, RESULTS
from featherstar.sweep.store import QUERY_BATCH, ResultStore

log = logging.getLogger(__name__)


def build_dataset(spec: SweepSpec, store: ResultStore, keys: Iterable[str] | None = None) -> xr.Dataset:
    """The sweep's Dataset from ``store`` (every design must be stored: run the sweep first).

    ``keys``: the grid's row keys in grid order when the caller has them (``SweepRun.keys``);
    otherwise every design is built and keyed again.
    """
    grid, opts = spec.grid, spec.options
    shape, size, cycles = grid.shape, grid.size, opts.cycles
    results = {c.name: np.full(size, np.nan) if c.dtype == "float64" else np.zeros(size, c.dtype) for c in RESULTS}
    diverged = np.zeros(size, bool)
    per_cycle = np.full((size, cycles), np.nan)
    batch: list[str] = []
    start = 0

    def fill(keys: list[str], offset: int) -> None:
        rows = store.get_many(keys)
        for j, key in enumerate(keys):
            if key not in rows:
                raise ValueError(f"design {offset + j} of the grid (key {key[:12]}...) is not in the store "
                                 f"{store.path}")
            r = rows[key]
            i = offset + j
            diverged[i] = r["status"] != "ok"
            for c in RESULTS:
                results[c.name][i] = r[c.name] if c.dtype == "float64" or not diverged[i] else False
            per_cycle[i] = r[PER_CYCLE.name]

    for key in grid_keys(spec) if keys is None else keys:
        batch.append(key)
        if len(batch) >= QUERY_BATCH:
            fill(batch, start)
            start += len(batch)
            batch = []
    if batch:
        fill(batch, start)
    dims = grid.names
    data_vars = {PER_CYCLE.name: (dims + ("cycle",), per_cycle.reshape(shape + (cycles,)), _cf(PER_CYCLE.attrs))}
    data_vars |= {c.name: (dims, results[c.name].reshape(shape), _cf(c.attrs)) for c in RESULTS}
    data_vars["diverged"] = (dims, diverged.reshape(shape),
                             {"units": "1", "long_name": "the simulation diverged (results NaN)"})
    coords: dict[str, tuple] = {a.name: (a.name, np.asarray(a.values), _coord_attrs(a.name)) for a in grid.axes}
    coords["cycle"] = ("cycle", np.arange(1, cycles + 1), {"units": "1", "long_name": "stroke cycle, 1-based"})
    for name, value in grid.base_values(opts).items():
        if name not in dims:
            coords[name] = ((), value, _coord_attrs(name))
    attrs = {
        "title": f"featherstar sweep {spec.name}",
        "model_version": MODEL_VERSION,
        "medium": opts.medium.name,
        "cycles": cycles,
        "servo": int(opts.servo is not None),
        "added_mass": int(opts.added_mass),
        "stroke_shape": opts.shape,
        "samples_per_cycle": opts.samples_per_cycle,
        "inflow_m_s": opts.inflow,
        "drag_models": ", ".join(f"{n}={type(m).__name__}" for n, m in opts.drags),
    }
    return xr.Dataset(data_vars, coords, attrs)


def _coord_attrs(name: str) -> dict:
    p = PARAMETERS[name]
    return _cf({"units": p.unit, "long_name": p.description} if p.unit else {"long_name": p.description})


def _cf(attrs: dict) -> dict:
    """``attrs`` with CF's "1" as the units of a flag, count or name (the schema leaves them out)."""
    return {"units": "1", **attrs} if not attrs.get("units") else attrs


def save_dataset(ds: xr.Dataset, path: str | Path, *,
                 history: str = "featherstar.sweep.save_dataset (Python API)") -> Path:
    """Write ``ds`` to ``path`` atomically as netCDF-4 (h5netcdf engine): temp file, fsync, rename.

    ``history``: the command line that made it (``featherstar.netcdf.write_netcdf``)."""
    from featherstar.netcdf import write_netcdf

    return write_netcdf(ds, path, history=history, model_version=str(ds.attrs.get("model_version", MODEL_VERSION)))


def load_dataset(path: str | Path) -> xr.Dataset:
    """Read a dataset written by ``save_dataset`` (fully loaded; the file is closed)."""
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()
