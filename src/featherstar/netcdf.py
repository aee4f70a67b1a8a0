"""Every netCDF file the package writes goes through here: CF-style attributes, then an atomic write.

The ground floor (beside ``io``): it imports nothing of featherstar's concept packages, so the
writer passes what only it knows (the model version, the board's firmware version) and the
command line comes from the CLI (``featherstar.cli`` puts it on ``args.command_line``).

Every variable, data variable and coordinate alike, carries ``units`` (a UDUNITS string; ``"1"``
for a dimensionless number, a count, a flag or a label; never empty) and ``long_name``. The file
carries the global attributes ``Conventions`` (:data:`CONVENTIONS`), ``featherstar_version``,
``model_version``, ``history`` (one line per writing: an ISO 8601 UTC timestamp and the command
line, newest first, as CF asks) and ``firmware_version`` where a board was involved.
"""

from __future__ import annotations

import datetime
import logging
import os
from pathlib import Path
from typing import TYPE_CHECKING, Final

if TYPE_CHECKING:
    import xarray as xr

log = logging.getLogger(__name__)

#: The CF conventions the attributes follow.
CONVENTIONS = "CF-1.10"

#: The netCDF-4 writer xarray uses for every file.
ENGINE: Final = "h5netcdf"

#: Global attributes every written file has (``firmware_version`` only where a board was involved).
GLOBAL_ATTRS = ("Conventions", "featherstar_version", "model_version", "history")


def missing_attrs(ds: "xr.Dataset") -> list[str]:
    """Names of the variables (data variables and coordinates) of ``ds`` without a non-empty
    ``units`` or ``long_name`` attribute, each as ``"name (units)"`` / ``"name (long_name)"``."""
    missing = []
    for name in [*ds.coords, *ds.data_vars]:
        attrs = ds[name].attrs
        for key in ("units", "long_name"):
            value = attrs.get(key)
            if not isinstance(value, str) or not value.strip():
                missing.append(f"{name} ({key})")
    return missing


def history_line(command_line: str, now: datetime.datetime | None = None) -> str:
    """One ``history`` line: ``"2025-01-31T12:00:00Z: featherstar swim ..."`` (UTC, seconds)."""
    if not isinstance(command_line, str) or not command_line.strip():
        raise ValueError(f"history needs the command line that made the file, got {command_line!r}")
    now = now or datetime.datetime.now(datetime.timezone.utc)
    return f"{now.astimezone(datetime.timezone.utc).strftime('%Y-%m-%dT%H:%M:%SZ')}: {command_line.strip()}"


def finish_attrs(ds: "xr.Dataset", *, history: str, model_version: str,
                 firmware_version: str | None = None) -> "xr.Dataset":
    """A shallow copy of ``ds`` with the global attributes set (``ds`` itself is not changed).

    Args:
        history: the command line that made the file (e.g. ``"featherstar swim --out r"``);
            a timestamped line is put before any history ``ds`` already has.
        model_version: the version of the model whose results the file holds
            (``featherstar.feather.MODEL_VERSION``).
        firmware_version: ``"MAJOR.MINOR.PATCH"`` of the board that was involved, if any.

    A variable without ``units`` or ``long_name`` is logged as a warning (the file is still
    written: an hour's run is not lost to a missing label); ``tests/core/test_netcdf_attrs.py``
    fails on it.
    """
    from featherstar import __version__

    if not isinstance(model_version, str) or not model_version:
        raise ValueError(f"model_version must be a non-empty string, got {model_version!r}")
    out = ds.copy(deep=False)
    before = str(ds.attrs.get("history", "")).strip()
    line = history_line(history)
    out.attrs.update(Conventions=CONVENTIONS, featherstar_version=__version__, model_version=model_version,
                     history=f"{line}\n{before}" if before else line)
    if firmware_version is not None:
        out.attrs["firmware_version"] = str(firmware_version)
    missing = missing_attrs(out)
    if missing:
        log.warning("netCDF variables without units or long_name: %s", ", ".join(missing))
    return out


def write_netcdf(ds: "xr.Dataset", path: str | os.PathLike, *, history: str, model_version: str,
                 firmware_version: str | None = None) -> Path:
    """Write ``ds`` with :func:`finish_attrs` to ``path`` atomically (netCDF-4, h5netcdf engine:
    temporary file, fsync, rename; a failed write leaves ``path`` untouched) and return the path."""
    from featherstar.io import atomic_path

    path = Path(path)
    finished = finish_attrs(ds, history=history, model_version=model_version, firmware_version=firmware_version)
    with atomic_path(path) as tmp:
        finished.to_netcdf(tmp, engine=ENGINE)
    return path


def import_writer() -> None:
    """Import what :func:`write_netcdf` imports at its first write (h5netcdf, h5py, and xarray's
    lookup of a dask scheduler, which imports ``distributed`` where dask is installed and not
    hidden, ``extras.hide_unused``: 0.2-0.3 s): one tiny Dataset written in memory. For a process
    that prepares ahead (``featherstar.sidecar``)."""
    import numpy as np
    import xarray as xr

    xr.Dataset({"x": ("x", np.zeros(1))}).to_netcdf(engine=ENGINE)
