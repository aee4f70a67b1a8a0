"""Calibration data files: one registry of readers, each saying whether it can open a file (as
xarray's backends do with ``guess_can_open``), and the loaders over it.

Readers, by kind of observation:

- ``thrust``: mean thrust per design as CSV (``width_mm,...,thrust_N,thrust_std_N,repeats``) and
  the rig's netCDF (``featherstar rig measure``: ``raw_force``, ``repeat_thrust``);
- ``shape``: feather shapes as CSV (``time_s, s_m or node, x_m, z_m``) and ``shape.nc``
  (``featherstar track feather``: ``shape``, ``frame_time``);
- ``tip``: tip angles as CSV (``time_s, tip_angle_rad``).

``load_observations`` takes every kind, ``load_data`` only thrust (what ``compare thrust`` and the
thrust-only fits read): the same readers, chosen the same way. Each file is recognised by its
suffix and then by its content (a CSV's header, a netCDF file's variables); where its suffix
leaves a single reader that one reads it, so its own message says what is wrong with the file.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Callable, Sequence

from featherstar.calibrate.data import Measurement, read_csv, read_rig
from featherstar.calibrate.shape.data import ShapeSeries, read_shape_csv, read_shape_nc, read_tip_csv

Item = Measurement | ShapeSeries
CSV_SUFFIXES = (".csv",)
NC_SUFFIXES = (".nc", ".h5", ".netcdf")


@dataclasses.dataclass(frozen=True)
class ReadOptions:
    """What a reader may need beyond the file: the design of shape files that record none
    (``shape.data.parse_design``), and standard errors replacing the series' own [m], [rad]."""

    design: dict[str, float] | None = None
    shape_sigma_m: float | None = None
    tip_sigma_rad: float | None = None


@dataclasses.dataclass(frozen=True)
class Reader:
    """One kind of file: ``name``, the observation ``kind`` it gives, its ``suffixes``,
    ``guess_can_open(path)`` (from its content; never raises) and ``read(path, options)``."""

    name: str
    kind: str
    description: str
    suffixes: tuple[str, ...]
    guess_can_open: Callable[[Path], bool]
    read: Callable[[Path, ReadOptions], list[Item]]


def _csv_header(path: Path) -> set[str]:
    try:
        with open(path, encoding="utf-8") as f:
            return {h.strip() for h in f.readline().split(",")}
    except (OSError, UnicodeDecodeError):
        return set()


def _nc_variables(path: Path) -> set[str]:
    import xarray as xr

    try:
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            return set(map(str, ds.variables))
    except (OSError, ValueError):
        return set()


READERS: tuple[Reader, ...] = (
    Reader("thrust csv", "thrust", "mean thrust (thrust_N, ...)", CSV_SUFFIXES,
           lambda p: "thrust_N" in _csv_header(p), lambda p, o: list(read_csv(p))),
    Reader("shape csv", "shape", "shape (time_s, s_m or node, x_m, z_m)", CSV_SUFFIXES,
           lambda p: bool({"x_m", "z_m"} & _csv_header(p)) and "thrust_N" not in _csv_header(p),
           lambda p, o: [read_shape_csv(p, o.design, o.shape_sigma_m)]),
    Reader("tip angle csv", "tip", "tip angle (time_s, tip_angle_rad)", CSV_SUFFIXES,
           lambda p: "tip_angle_rad" in _csv_header(p) and not {"thrust_N", "x_m", "z_m"} & _csv_header(p),
           lambda p, o: [read_tip_csv(p, o.design, o.tip_sigma_rad)]),
    Reader("rig netcdf", "thrust", "a rig file (raw_force, repeat_thrust)", NC_SUFFIXES,
           lambda p: bool({"raw_force", "repeat_thrust"} & _nc_variables(p)), lambda p, o: list(read_rig(p))),
    Reader("shape netcdf", "shape", "a shape file (shape, frame_time)", NC_SUFFIXES,
           lambda p: bool({"shape", "frame_time"} & _nc_variables(p)),
           lambda p, o: [read_shape_nc(p, o.design, o.shape_sigma_m, o.tip_sigma_rad)]),
)
#: Every kind, and the kinds of a thrust-only load.
ALL_KINDS = ("thrust", "shape", "tip")
THRUST_KINDS = ("thrust",)
#: What each set of kinds expects of a file's suffix (the message for a file none can read).
_EXPECTED = {ALL_KINDS: "expected .csv (mean thrust, shape or tip angle) or .nc (rig measure or track feather)",
             THRUST_KINDS: "expected .csv (mean thrust per design) or .nc (rig measure)"}


def reader_for(path: Path, kinds: Sequence[str] = ALL_KINDS) -> Reader:
    """The reader of ``path`` among those of ``kinds``; ValueError naming the file and what it is not."""
    kinds = tuple(kinds)
    candidates = [r for r in READERS if r.kind in kinds and path.suffix.lower() in r.suffixes]
    if not candidates:
        expected = _EXPECTED.get(kinds, "expected one of: " + "; ".join(r.description for r in READERS
                                                                        if r.kind in kinds))
        raise ValueError(f"data file {str(path)!r}: {expected}")
    if path.suffix.lower() in NC_SUFFIXES and not _nc_variables(path):
        raise ValueError(f"data file {str(path)!r} is not a netCDF file (truncated, another kind of file named "
                         ".nc, or holding no variables)")
    if path.suffix.lower() in CSV_SUFFIXES:
        from featherstar.io import check_text_file

        check_text_file(path, "data file", "CSV in UTF-8")
    if len(candidates) == 1:
        return candidates[0]
    for r in candidates:
        if r.guess_can_open(path):
            return r
    if path.suffix.lower() in NC_SUFFIXES:
        raise ValueError(f"data file {str(path)!r}: neither " + " nor ".join(r.description for r in candidates))
    names = [r.description for r in candidates]
    raise ValueError(f"data file {str(path)!r}: its columns fit no known kind: "
                     + (", ".join(names[:-1]) + " or " + names[-1]))


def load_observations(paths: Sequence[str | Path], design: dict[str, float] | None = None,
                      shape_sigma_m: float | None = None, tip_sigma_rad: float | None = None,
                      kinds: Sequence[str] = ALL_KINDS) -> list[Item]:
    """Every measurement and series of ``paths`` (of the ``kinds`` given), recognised by content and
    checked; ``design`` is the design of shape files that record none; ``shape_sigma_m`` [m] /
    ``tip_sigma_rad`` [rad] replace the series' standard errors. ValueError naming the file and the
    value."""
    if not paths:
        raise ValueError("calibration needs at least one --data file")
    for v, name in ((shape_sigma_m, "--shape-sigma-m"), (tip_sigma_rad, "--tip-angle-sigma-deg")):
        if v is not None and not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
    options = ReadOptions(design, shape_sigma_m, tip_sigma_rad)
    out: list[Item] = []
    for p in map(Path, paths):
        if not p.is_file():
            raise ValueError(f"data file {str(p)!r} does not exist")
        out += reader_for(p, kinds).read(p, options)
    return out


def load_data(paths: Sequence[str | Path]) -> list[Measurement]:
    """Every thrust measurement of ``paths`` (.csv or .nc), checked: ``load_observations`` of the
    thrust readers only."""
    return [m for m in load_observations(paths, kinds=THRUST_KINDS) if isinstance(m, Measurement)]
