"""Feather shapes and tip angles over time (side-view video of a feather on the rig), read and
checked before any simulation.

Three sources, recognised by content (``calibrate.readers.load_observations``):

- ``shape.nc`` of ``featherstar track feather``: ``shape`` (frame, node, axis=[x, z]) [m] in the
  root frame (x along the rest direction, z up), ``tip_angle`` (frame) [rad], ``length`` (frame)
  [m] (arc length seen), ``quality`` (frame; 0 ok), coordinate ``frame_time`` (frame) [s]. Node k of
  a frame sits at arc length k / (nodes - 1) x that frame's ``length`` (the tracker spaces them
  evenly in arc length along what it saw); without ``length``, at that fraction of the feather's
  length. Frames flagged other than ok are left out.
- CSV of centreline points, one row per point and frame: ``time_s, s_m, x_m, z_m`` (``s_m`` the
  arc length from the root [m]) or ``time_s, node, x_m, z_m`` (``node`` 0 at the root, the largest
  at the tip, evenly spaced in arc length), optional ``sigma_m``; rows of one frame share its
  time, and times never decrease down the file.
- CSV of tip angles: ``time_s, tip_angle_rad``, optional ``tip_angle_sigma_rad``; times increasing.
  The model's tip angle is then its tip element's direction (from a shape.nc: the direction
  between the two last tracked nodes, as the tracker measures it).

The design and stroke: the file's attributes ``width_mm, length_mm, rise_s, fall_s, hold_s``
(optional ``amplitude_deg``, default 40, and ``shape``, default cosine), as a rig file carries
them, or the CSV's columns of those names (constant down the file), or ``--shape-design
W,L,RISE,FALL,HOLD[,AMPLITUDE_DEG]`` for the files that carry none (a file that carries a
different one is refused: which one is right cannot be told). The stroke's time origin: the
attribute ``stroke_start_s`` (the video time at which a stroke began its rise) when there is one;
otherwise the fit treats it as a nuisance parameter per series (``predict``: profiled out).

Standard errors, in this order: ``--shape-sigma-m`` / ``--tip-angle-sigma-deg`` when given (the
user's statement wins); the file's own (``shape_sigma`` (frame, node) [m] variable or
``point_sigma_m`` attribute of a shape.nc, the ``sigma_m`` / ``tip_angle_sigma_rad`` columns);
the tracker's measured accuracy, TRACK_POINT_SIGMA_PX pixels at the file's ``scale_px_per_m``
(a tip angle: sqrt(2) x that over the last segment's length); otherwise refused.

Refused, naming the file and the value: missing columns or variables, non-numbers, NaN times,
no finite point, times not increasing, fewer than MIN_FRAMES frames, coordinates larger than
MAX_EXTENT x the feather's length (a file in mm), designs outside ``data.VALIDITY``.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Sequence

import numpy as np

from featherstar.calibrate.data import VALIDITY, _check_design
from featherstar.stroke import Stroke

#: One coordinate's standard error of a tracked centreline point [px]: ``track feather`` measured
#: a shape RMS of 0.26 mm at 2000 px/m on rendered videos (docs/track.md), 0.52 px of the points'
#: distance, so ~0.37 px per coordinate; we take 0.5 px to allow for real videos' blur.
TRACK_POINT_SIGMA_PX = 0.5
#: Fewest frames with a finite observation a series needs.
MIN_FRAMES = 4
#: Largest |x|, |z| or arc length, as a multiple of the feather's length (a CSV in mm reads 1000x).
MAX_EXTENT = 1.5
DESIGN_KEYS = ("width_mm", "length_mm", "rise_s", "fall_s", "hold_s")
SHAPE_COLUMNS = ("time_s", "x_m", "z_m")
TIP_COLUMNS = ("time_s", "tip_angle_rad")


@dataclasses.dataclass(frozen=True)
class ShapeSeries:
    """A feather's centreline and/or tip angle over time, on the video's clock.

    Attributes:
        width_mm, length_mm, stroke: the design (edge units, Stroke in SI).
        time_s: (K,) frame times [s], increasing, on the video's clock.
        s_m: (K, M) arc length of each point from the root [m], or None (tip angles only).
        points: (K, M, 2) x, z [m] in the root frame (NaN: not seen), or None.
        point_sigma_m: (K, M) standard error of each coordinate [m], or None.
        tip_angle_rad: (K,) [rad] (NaN: not seen), or None.
        tip_sigma_rad: (K,) [rad], or None.
        tip_s_m: (K, 2) arc lengths [m] of the two points whose direction is the tip angle, or None
            (the model's tip element).
        offset_s: video time at which a stroke began [s], or None (fitted as a nuisance).
        source: the file.
    """

    width_mm: float
    length_mm: float
    stroke: Stroke
    time_s: np.ndarray
    s_m: np.ndarray | None = None
    points: np.ndarray | None = None
    point_sigma_m: np.ndarray | None = None
    tip_angle_rad: np.ndarray | None = None
    tip_sigma_rad: np.ndarray | None = None
    tip_s_m: np.ndarray | None = None
    offset_s: float | None = None
    source: str = ""

    @property
    def label(self) -> str:
        s = self.stroke
        return f"{self.width_mm:g}x{self.length_mm:g} [{s.rise:g},{s.fall:g},{s.hold:g}]"


def parse_design(text: str, flag: str = "--shape-design") -> dict[str, float]:
    """``40,120,0.1,0.5,0[,40]`` (the value of ``flag``) -> {width_mm, length_mm, rise_s, fall_s,
    hold_s[, amplitude_deg]}, checked against the model's validity ranges."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) not in (5, 6):
        raise ValueError(f"{flag} needs WIDTH_MM,LENGTH_MM,RISE_S,FALL_S,HOLD_S[,AMPLITUDE_DEG], got {text!r}")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise ValueError(f"{flag}: every value must be a number, got {text!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"{flag}: every value must be finite, got {text!r}")
    out = dict(zip(DESIGN_KEYS + ("amplitude_deg",), values))
    _check_design(out, flag)
    if "amplitude_deg" in out:              # the stroke's physical range, as --amplitude-deg's
        from featherstar.design.quantities import RANGES

        RANGES["amplitude_deg"].check(out["amplitude_deg"], f"{flag} {text!r}")
    return out


def _design(found: dict[str, float] | None, flag: dict[str, float] | None, where: str,
            shape: str = "cosine") -> tuple[float, float, Stroke]:
    if found is not None and flag is not None:
        same = all(math.isclose(found[k], flag[k], rel_tol=1e-9, abs_tol=1e-12) for k in DESIGN_KEYS) and \
            math.isclose(found.get("amplitude_deg", 40.0), flag.get("amplitude_deg", 40.0))
        if not same:
            raise ValueError(f"{where} records the design {_text(found)} but --shape-design says {_text(flag)}")
    d = found if found is not None else flag
    if d is None:
        raise ValueError(f"{where} records no design (attributes {', '.join(DESIGN_KEYS)}): give --shape-design "
                         f"WIDTH_MM,LENGTH_MM,RISE_S,FALL_S,HOLD_S")
    _check_design(d, where)
    amp = d.get("amplitude_deg", 40.0)
    if not 0 < amp <= 90:
        raise ValueError(f"{where}: amplitude_deg must be in (0, 90], got {amp!r}")
    return d["width_mm"], d["length_mm"], Stroke(d["rise_s"], d["fall_s"], d["hold_s"], math.radians(amp), shape)


def _text(d: dict[str, float]) -> str:
    return ",".join(f"{d[k]:g}" for k in DESIGN_KEYS) + (f",{d['amplitude_deg']:g}" if "amplitude_deg" in d else "")


def _check_times(t: np.ndarray, where: str, strict: bool = True) -> None:
    if not np.all(np.isfinite(t)):
        raise ValueError(f"{where}: time_s must be finite, got {float(t[~np.isfinite(t)][0])!r}")
    d = np.diff(t)
    bad = np.flatnonzero(d <= 0 if strict else d < 0)
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"{where}: times must increase, but time {float(t[i + 1])!r} s follows {float(t[i])!r} s")


def _check_extent(values: np.ndarray, name: str, length_m: float, where: str) -> None:
    v = values[np.isfinite(values)]
    if v.size and np.max(np.abs(v)) > MAX_EXTENT * length_m:
        raise ValueError(f"{where}: {name} reaches {float(np.max(np.abs(v)))!r} m, more than {MAX_EXTENT:g} x "
                         f"the feather's length {length_m:g} m (a file in mm? {name} must be in metres)")


def _check_sigma(sigma: np.ndarray, name: str, where: str) -> None:
    s = np.asarray(sigma, float)
    if s.size and not (np.all(np.isfinite(s)) and np.all(s > 0)):
        bad = float(s[~(np.isfinite(s) & (s > 0))][0])
        raise ValueError(f"{where}: {name} must be finite and > 0, got {bad!r}")


def _count_frames(series: ShapeSeries, where: str) -> ShapeSeries:
    seen = np.zeros(series.time_s.size, bool)
    if series.points is not None:
        seen |= np.isfinite(series.points).all(axis=-1).any(axis=-1)
    if series.tip_angle_rad is not None:
        seen |= np.isfinite(series.tip_angle_rad)
    if not seen.any():
        raise ValueError(f"{where}: no finite shape point or tip angle (NaN only)")
    if seen.sum() < MIN_FRAMES:
        raise ValueError(f"{where}: {int(seen.sum())} frames with a finite observation; need {MIN_FRAMES}")
    return series


def read_shape_nc(path: Path, design: dict[str, float] | None = None, shape_sigma_m: float | None = None,
                  tip_sigma_rad: float | None = None) -> ShapeSeries:
    """A ``track feather`` shape.nc (see the module docstring)."""
    import xarray as xr

    where = f"shape file {str(path)!r}"
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        ds = ds.load()
    missing = [v for v in ("shape", "frame_time") if v not in ds.variables]
    if missing:
        raise ValueError(f"{where}: variables {', '.join(missing)} are missing (expected the shape.nc of "
                         f"`featherstar track feather`: shape (frame, node, axis), frame_time)")
    found = {k: float(ds.attrs[k]) for k in DESIGN_KEYS + ("amplitude_deg",) if k in ds.attrs}
    if found and not all(k in found for k in DESIGN_KEYS):
        raise ValueError(f"{where}: design attributes {', '.join(k for k in DESIGN_KEYS if k not in found)} "
                         f"are missing beside {', '.join(found)}")
    w, l, stroke = _design(found or None, design, where, str(ds.attrs.get("shape", "cosine")))
    length_m = l * 1e-3
    shape = ds["shape"].transpose("frame", "node", "axis").values.astype(float)
    t = np.asarray(ds["frame_time"].values, float)
    _check_times(t, where)
    ok = np.ones(t.size, bool) if "quality" not in ds else np.asarray(ds["quality"].values) == 0
    shape[~ok] = np.nan
    nodes = shape.shape[1]
    if nodes < 2:
        raise ValueError(f"{where}: needs >= 2 nodes per frame, got {nodes}")
    frac = np.arange(nodes) / (nodes - 1)
    seen_len = np.asarray(ds["length"].values, float) if "length" in ds else np.full(t.size, length_m)
    seen_len = np.where(np.isfinite(seen_len), seen_len, length_m)
    _check_extent(shape, "shape", length_m, where)
    _check_extent(seen_len, "length", length_m, where)
    s = frac[None, :] * seen_len[:, None]
    tip = np.asarray(ds["tip_angle"].values, float).copy() if "tip_angle" in ds else None
    if tip is not None:
        tip[~ok] = np.nan
    px = float(ds.attrs["scale_px_per_m"]) if "scale_px_per_m" in ds.attrs else None
    if shape_sigma_m is not None:
        sig = np.full(s.shape, float(shape_sigma_m))
    elif "shape_sigma" in ds:
        sig = ds["shape_sigma"].transpose("frame", "node").values.astype(float)
        _check_sigma(sig[np.isfinite(shape).all(axis=-1)], "shape_sigma", where)
    elif "point_sigma_m" in ds.attrs:
        sig = np.full(s.shape, float(ds.attrs["point_sigma_m"]))
    elif px is not None and math.isfinite(px) and px > 0:
        sig = np.full(s.shape, TRACK_POINT_SIGMA_PX / px)
    else:
        raise ValueError(f"{where}: no standard error for the points (no shape_sigma, point_sigma_m or "
                         f"scale_px_per_m): give --shape-sigma-m")
    _check_sigma(sig[np.isfinite(shape).all(axis=-1)], "the points' standard error", where)
    seg = (seen_len / (nodes - 1))
    if tip_sigma_rad is not None:
        tsig = np.full(t.size, float(tip_sigma_rad))
    else:  # the direction between the last two points, each with the points' error
        tsig = math.sqrt(2.0) * sig[:, -1] / seg
    keep = np.isfinite(shape).all(axis=-1).any(axis=-1) | (np.isfinite(tip) if tip is not None else False)
    offset = float(ds.attrs["stroke_start_s"]) if "stroke_start_s" in ds.attrs else None
    series = ShapeSeries(w, l, stroke, t[keep], s[keep], shape[keep], sig[keep],
                         None if tip is None else tip[keep], tsig[keep],
                         np.stack([s[keep, -2], s[keep, -1]], axis=1), offset, str(path))
    return _count_frames(series, where)


def _read_rows(path: Path, needed: Sequence[str], where: str) -> tuple[list[str], list[dict[str, str]]]:
    from featherstar.io import read_csv_rows

    header, rows = read_csv_rows(path, "data file")
    missing = [c for c in needed if c not in header]
    if missing:
        raise ValueError(f"{where}: missing columns {', '.join(missing)} (needs {', '.join(needed)})")
    if not rows:
        raise ValueError(f"{where} has no rows")
    return header, rows


def _column(rows: list[dict[str, str]], name: str, where: str, finite: bool = False) -> np.ndarray:
    out = np.empty(len(rows))
    for i, row in enumerate(rows):
        text = (row.get(name) or "").strip()
        try:
            out[i] = float(text) if text else math.nan
        except ValueError:
            raise ValueError(f"{where} line {i + 2}: {name} must be a number, got {text!r}") from None
        if finite and not math.isfinite(out[i]):
            raise ValueError(f"{where} line {i + 2}: {name} must be finite, got {text!r}")
    return out


def _csv_design(header: list[str], rows: list[dict[str, str]], where: str) -> dict[str, float] | None:
    present = [k for k in DESIGN_KEYS + ("amplitude_deg",) if k in header]
    if not present:
        return None
    if not all(k in header for k in DESIGN_KEYS):
        raise ValueError(f"{where}: design columns {', '.join(k for k in DESIGN_KEYS if k not in header)} are "
                         f"missing beside {', '.join(present)}")
    out = {}
    for k in present:
        col = _column(rows, k, where, finite=True)
        if np.ptp(col) > 0:
            raise ValueError(f"{where}: {k} must be the same on every row (one design per file), got "
                             f"{float(col.min())!r} and {float(col.max())!r}")
        out[k] = float(col[0])
    return out


def read_shape_csv(path: Path, design: dict[str, float] | None = None,
                   shape_sigma_m: float | None = None) -> ShapeSeries:
    """A CSV of centreline points (see the module docstring)."""
    where = f"shape file {str(path)!r}"
    header, rows = _read_rows(path, SHAPE_COLUMNS, where)
    if "s_m" not in header and "node" not in header:
        raise ValueError(f"{where}: missing column s_m or node (needs time_s, s_m or node, x_m, z_m)")
    w, l, stroke = _design(_csv_design(header, rows, where), design, where)
    length_m = l * 1e-3
    t = _column(rows, "time_s", where, finite=True)
    _check_times(t, where, strict=False)
    x = _column(rows, "x_m", where)
    z = _column(rows, "z_m", where)
    if "s_m" in header:
        s = _column(rows, "s_m", where, finite=True)
        if np.any(s < 0):
            raise ValueError(f"{where}: s_m must be >= 0, got {float(s.min())!r}")
        _check_extent(s, "s_m", length_m, where)
    else:
        node = _column(rows, "node", where, finite=True)
        bad = (node < 0) | (node != np.round(node))
        if bad.any():
            raise ValueError(f"{where}: node must be whole numbers >= 0, got {float(node[bad][0])!r}")
        if node.max() < 1:
            raise ValueError(f"{where}: node needs values above 0 (0 is the root)")
        s = node / node.max() * length_m
    _check_extent(x, "x_m", length_m, where)
    _check_extent(z, "z_m", length_m, where)
    if shape_sigma_m is not None:
        sig = np.full(t.size, float(shape_sigma_m))
    elif "sigma_m" in header:
        sig = _column(rows, "sigma_m", where)
        _check_sigma(sig[np.isfinite(x) & np.isfinite(z)], "sigma_m", where)
    else:
        raise ValueError(f"{where}: no standard error for the points (no sigma_m column): give --shape-sigma-m")
    times, frame = np.unique(t, return_inverse=True)
    counts = np.bincount(frame)
    m = int(counts.max())
    s_km = np.full((times.size, m), np.nan)
    pts = np.full((times.size, m, 2), np.nan)
    sg = np.full((times.size, m), np.nan)
    slot = np.zeros(t.size, int)
    seen = np.zeros(times.size, int)
    for i, k in enumerate(frame):
        slot[i] = seen[k]
        seen[k] += 1
    s_km[frame, slot] = s
    pts[frame, slot, 0] = x
    pts[frame, slot, 1] = z
    sg[frame, slot] = sig
    pts[~np.isfinite(s_km)] = np.nan
    s_km = np.where(np.isfinite(s_km), s_km, 0.0)
    series = ShapeSeries(w, l, stroke, times, s_km, pts, np.where(np.isfinite(sg), sg, 1.0), source=str(path))
    return _count_frames(series, where)


def read_tip_csv(path: Path, design: dict[str, float] | None = None,
                 tip_sigma_rad: float | None = None) -> ShapeSeries:
    """A CSV of tip angles (see the module docstring)."""
    where = f"tip-angle file {str(path)!r}"
    header, rows = _read_rows(path, TIP_COLUMNS, where)
    w, l, stroke = _design(_csv_design(header, rows, where), design, where)
    t = _column(rows, "time_s", where, finite=True)
    _check_times(t, where)
    a = _column(rows, "tip_angle_rad", where)
    fin = a[np.isfinite(a)]
    if fin.size and np.max(np.abs(fin)) > math.pi:
        raise ValueError(f"{where}: tip_angle_rad reaches {float(np.max(np.abs(fin)))!r}, beyond pi "
                         f"(a file in degrees? tip_angle_rad must be in radians)")
    if tip_sigma_rad is not None:
        sig = np.full(t.size, float(tip_sigma_rad))
    elif "tip_angle_sigma_rad" in header:
        sig = _column(rows, "tip_angle_sigma_rad", where)
        _check_sigma(sig[np.isfinite(a)], "tip_angle_sigma_rad", where)
    else:
        raise ValueError(f"{where}: no standard error (no tip_angle_sigma_rad column): give --tip-angle-sigma-deg")
    series = ShapeSeries(w, l, stroke, t, tip_angle_rad=a, tip_sigma_rad=np.where(np.isfinite(sig), sig, 1.0),
                         source=str(path))
    return _count_frames(series, where)


__all__ = ["ShapeSeries", "read_shape_nc", "read_shape_csv", "read_tip_csv", "parse_design", "VALIDITY"]
