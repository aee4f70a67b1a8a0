"""Measured swim trajectories for ``featherstar calibrate swim``: read, check, and estimate their noise.

Accepted files (each checked before any simulation; ValueError naming the file and the value):

- CSV with ``time_s`` and world positions ``x_m``, ``y_m``, ``z_m`` [m] (z up, as the swim
  simulator's world frame), an optional ``heading_rad`` (the body's azimuth in the top view); a
  position column may be absent (a planar camera: only what is observed is fitted) and a cell
  may be empty or NaN (a dropped frame); at least one position column is needed.
- netCDF from ``featherstar track swim`` (track.nc: ``x``, ``y`` on the camera's plane, ``heading``
  [deg], ``quality``; frames whose quality is not 0 are dropped). Its plane is the camera's:
  ``plane="xy"`` (top view: x, y are world x, y) or ``"xz"`` (side view: the track's y is world z;
  the marker heading is then not a top-view azimuth and is not used).
- netCDF with ``position`` (time, xyz) [m] (``featherstar swim``'s trajectory.nc), or with ``x``,
  ``y``, ``z`` variables in world axes.

Each trajectory needs its configuration (``111111,011111``) and controller (rise, fall, hold [s],
one stroke for every layer): from the netCDF attributes ``configuration`` (or
``attached_start``) and ``controller`` ("RISE,FALL,HOLD", or ``rise_s``/``fall_s``/``hold_s``),
else from the command line (one value for all files or one per file). A command-line value that
differs from a file's attribute is refused, not silently preferred.

Times must increase strictly; rows with a NaN time are refused (a frame without a time stamp is
not a dropped frame). Positions may have gaps; nothing is interpolated.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from pathlib import Path
from typing import Sequence

import numpy as np

from featherstar.calibrate.data import VALIDITY
from featherstar.calibrate.swim.parameters import PLANES

log = logging.getLogger(__name__)

#: Fewest observed samples of a trajectory: a start offset, a speed and a transient need more.
MIN_SAMPLES = 8
#: Smallest position noise the fit assumes [m]: below any camera's resolution; keeps the weights
#: finite for noise-free (simulated) data.
MIN_POSITION_SIGMA_M = 1e-5
#: Smallest heading noise [rad] (same reason).
MIN_HEADING_SIGMA_RAD = 1e-5
#: Largest plausible |position| [m]: a file in millimetres is refused, not fitted.
MAX_POSITION_M = 100.0
CSV_TIME = "time_s"
CSV_AXES = ("x_m", "y_m", "z_m")
CSV_HEADING = "heading_rad"


@dataclasses.dataclass(frozen=True)
class SwimTrajectory:
    """One measured swim.

    Attributes:
        path: the file.
        time: (n,) sample times [s] on the file's clock (origin unknown: the fit finds the offset).
        position: (n, 3) world position [m]; NaN where missing or not observed.
        observed: (3,) bool, the world axes the file observes.
        heading: (n,) top-view azimuth [rad] (unwrapped, NaN where missing), or None.
        configuration: the attached feathers, ``"111111,011111"``.
        controller: (rise, fall, hold) [s] of every layer's stroke.
        sigma: (3,) position noise per axis [m] (NaN for an axis not observed).
        heading_sigma: heading noise [rad] (NaN without heading).
    """

    path: str
    time: np.ndarray
    position: np.ndarray
    observed: tuple[bool, bool, bool]
    heading: np.ndarray | None
    configuration: str
    controller: tuple[float, float, float]
    sigma: np.ndarray
    heading_sigma: float = math.nan

    @property
    def label(self) -> str:
        r, f, h = self.controller
        return f"{Path(self.path).name} {self.configuration} [{r:g},{f:g},{h:g}]"

    @property
    def axes(self) -> tuple[int, ...]:
        return tuple(i for i in range(3) if self.observed[i])

    @property
    def span(self) -> float:
        return float(self.time[-1] - self.time[0])

    def samples(self) -> int:
        n = sum(int(np.isfinite(self.position[:, a]).sum()) for a in self.axes)
        return n + (int(np.isfinite(self.heading).sum()) if self.heading is not None else 0)


def noise_sigma(t: np.ndarray, x: np.ndarray) -> float:
    """Noise estimate [x's unit] of samples x (n,) at times t (n,) from third differences over
    runs of four consecutive finite samples evenly spaced (within 1 %): a third difference of
    white noise has variance 20 sigma^2, a smooth motion's (jerk dt^3) is far below a camera's
    noise. Robust to outliers (a mis-tracked frame): differences beyond 5 robust sigmas (median
    absolute value / 0.6745) are left out, then the RMS of the rest, which is ~2x more efficient
    than the median. NaN when fewer than 4 such runs."""
    ok = np.isfinite(x)
    d3 = []
    for i in range(len(x) - 3):
        if ok[i:i + 4].all():
            dt = np.diff(t[i:i + 4])
            if np.ptp(dt) <= 0.01 * dt.mean():
                d3.append(x[i + 3] - 3 * x[i + 2] + 3 * x[i + 1] - x[i])
    if len(d3) < 4:
        return math.nan
    d = np.asarray(d3)
    robust = float(np.median(np.abs(d)) / 0.6745)
    kept = d[np.abs(d) <= 5 * robust] if robust > 0 else d
    return float(np.sqrt(np.mean(kept**2)) / math.sqrt(20.0))


def parse_controller(text: str, where: str) -> tuple[float, float, float]:
    """``"0.1,0.5,0"`` -> (rise, fall, hold) [s], each within the feather model's validity."""
    try:
        vals = tuple(float(v) for v in str(text).split(","))
    except ValueError:
        vals = ()
    if len(vals) != 3:
        raise ValueError(f"{where}: controller must be RISE,FALL,HOLD in s, got {text!r}")
    for key, v in zip(("rise_s", "fall_s", "hold_s"), vals):
        low, high = VALIDITY[key]
        if not math.isfinite(v) or not low <= v <= high:
            raise ValueError(f"{where}: controller {key} = {v!r} is outside the model's validity [{low:g}, {high:g}]")
    return vals[0], vals[1], vals[2]


def _read_csv(path: Path):
    from featherstar.io import read_csv_rows

    header, rows = read_csv_rows(path, "data file")
    if CSV_TIME not in header:
        raise ValueError(f"data file {str(path)!r}: missing column {CSV_TIME} (needs {CSV_TIME} and at least one "
                         f"of {', '.join(CSV_AXES)}; optional {CSV_HEADING})")
    axes = [c for c in CSV_AXES if c in header]
    if not axes:
        raise ValueError(f"data file {str(path)!r}: missing position columns: needs at least one of "
                         f"{', '.join(CSV_AXES)}, got {', '.join(header)}")
    if not rows:
        raise ValueError(f"data file {str(path)!r} has no rows")

    def number(row, col, line, allow_nan):
        text = (row.get(col) or "").strip()
        if text == "" and allow_nan:
            return math.nan
        try:
            v = float(text)
        except ValueError:
            raise ValueError(f"data file {str(path)!r} line {line}: {col} must be a number, got {text!r}") from None
        if not allow_nan and not math.isfinite(v):
            raise ValueError(f"data file {str(path)!r} line {line}: {col} must be finite, got {text!r}")
        if math.isinf(v):
            raise ValueError(f"data file {str(path)!r} line {line}: {col} is infinite, got {text!r}")
        return v

    t = np.array([number(r, CSV_TIME, i + 2, False) for i, r in enumerate(rows)])
    pos = np.full((len(rows), 3), np.nan)
    for c in axes:
        pos[:, CSV_AXES.index(c)] = [number(r, c, i + 2, True) for i, r in enumerate(rows)]
    heading = (np.array([number(r, CSV_HEADING, i + 2, True) for i, r in enumerate(rows)])
               if CSV_HEADING in header else None)
    observed = tuple(c in axes for c in CSV_AXES)
    return t, pos, observed, heading, {}


def _read_netcdf(path: Path, plane: str):
    import xarray as xr

    try:
        ds = xr.load_dataset(path)
    except Exception as exc:  # noqa: BLE001 - any reader failure is a bad file
        raise ValueError(f"data file {str(path)!r} is not a readable netCDF file: {exc}") from None
    if "time" not in ds.variables:
        raise ValueError(f"data file {str(path)!r}: no 'time' variable (needs time and x, y[, z] or position)")
    t = np.asarray(ds["time"].values, float)
    n = len(t)
    pos = np.full((n, 3), np.nan)
    heading = None
    if "position" in ds:
        pos[:] = np.asarray(ds["position"].values, float).reshape(n, 3)
        observed = (True, True, True)
    elif "x" in ds and "y" in ds:
        x, y = np.asarray(ds["x"].values, float), np.asarray(ds["y"].values, float)
        if "z" in ds:
            pos[:, 0], pos[:, 1], pos[:, 2] = x, y, np.asarray(ds["z"].values, float)
            observed = (True, True, True)
        else:
            a, b = PLANES[plane]
            pos[:, a], pos[:, b] = x, y
            observed = tuple(i in (a, b) for i in range(3))  # type: ignore[assignment]
        if "quality" in ds:  # featherstar track swim: only frames flagged OK are positions
            bad = np.asarray(ds["quality"].values) != 0
            pos[bad] = np.nan
        if "heading" in ds and plane == "xy":
            h = np.asarray(ds["heading"].values, float)
            if str(ds["heading"].attrs.get("units", "rad")).startswith("deg"):
                h = np.radians(h)
            if "quality" in ds:
                h = np.where(np.asarray(ds["quality"].values) != 0, np.nan, h)
            heading = h if np.isfinite(h).any() else None
    else:
        raise ValueError(f"data file {str(path)!r}: no position variables (needs 'position' (time, xyz) or "
                         f"'x', 'y'[, 'z']), has {', '.join(map(str, ds.data_vars))}")
    if "event_time" in ds and ds["event_time"].size:
        log.warning("data file %s has %d events; calibrate swim simulates no events (a detachment or a layer "
                    "switched during the record is not modelled): fit runs without them", path, ds["event_time"].size)
    attrs = dict(ds.attrs)
    return t, pos, observed, heading, attrs


def _attr_configuration(attrs: dict) -> str | None:
    for key in ("configuration", "attached_start"):
        if key in attrs:
            return str(attrs[key])
    return None


def _attr_controller(attrs: dict, where: str) -> tuple[float, float, float] | None:
    if "controller" in attrs:
        return parse_controller(str(attrs["controller"]), where + " attribute 'controller'")
    if all(k in attrs for k in ("rise_s", "fall_s", "hold_s")):
        return parse_controller(",".join(str(attrs[k]) for k in ("rise_s", "fall_s", "hold_s")), where)
    return None


def _per_file(values: Sequence[str] | None, n: int, flag: str) -> list[str | None]:
    if not values:
        return [None] * n
    if len(values) == 1:
        return [values[0]] * n
    if len(values) != n:
        raise ValueError(f"{flag} takes one value for all data files or one per file ({n}), got {len(values)}")
    return list(values)


def read_trajectory(path: str | Path, *, configuration: str | None = None, controller: str | None = None,
                    plane: str = "xy", position_sigma: float | None = None,
                    heading_sigma: float | None = None) -> SwimTrajectory:
    """One checked trajectory (see the module docstring).

    Args:
        configuration, controller: from the command line, or None (then the file's attributes).
        plane: a two-coordinate netCDF track's plane, ``xy`` or ``xz``.
        position_sigma: noise [m] of every position, or None to estimate it per axis (:func:`noise_sigma`).
        heading_sigma: noise [rad] of the heading, or None to estimate it.
    """
    p = Path(path)
    where = f"data file {str(p)!r}"
    if plane not in PLANES:
        raise ValueError(f"--plane must be one of {', '.join(PLANES)}, got {plane!r}")
    if not p.is_file():
        raise ValueError(f"{where} does not exist")
    if p.suffix.lower() in (".nc", ".nc4", ".netcdf", ".h5"):
        t, pos, observed, heading, attrs = _read_netcdf(p, plane)
    else:
        t, pos, observed, heading, attrs = _read_csv(p)
    if len(t) < 2 or not np.all(np.isfinite(t)):
        raise ValueError(f"{where}: time must be finite in every row, got {int(np.sum(~np.isfinite(t)))} "
                         f"non-finite of {len(t)}")
    steps = np.diff(t)
    if np.any(steps <= 0):
        i = int(np.flatnonzero(steps <= 0)[0])
        raise ValueError(f"{where}: times must increase, got {float(t[i])!r} s then {float(t[i + 1])!r} s "
                         f"(row {i + 2})")
    finite = np.isfinite(pos[:, list(i for i in range(3) if observed[i])])
    if not finite.any():
        raise ValueError(f"{where}: every position is NaN (no tracked sample)")
    big = np.nanmax(np.abs(np.where(np.isfinite(pos), pos, 0.0)))
    if big > MAX_POSITION_M:
        raise ValueError(f"{where}: |position| reaches {big:g} m, above {MAX_POSITION_M:g} m "
                         f"(a file in mm? positions must be in metres)")
    rows = finite.any(axis=1)
    if rows.sum() < MIN_SAMPLES:
        raise ValueError(f"{where}: {int(rows.sum())} tracked samples, need at least {MIN_SAMPLES}")
    # drop leading and trailing rows without any observation (the fit's span is the tracked one)
    first, last = int(np.flatnonzero(rows)[0]), int(np.flatnonzero(rows)[-1])
    t, pos = t[first:last + 1], pos[first:last + 1]
    if heading is not None:
        heading = heading[first:last + 1]
        ok = np.isfinite(heading)
        if ok.sum() >= 2:
            heading = heading.copy()
            heading[ok] = np.unwrap(heading[ok])
        else:
            heading = None

    cfg = _attr_configuration(attrs)
    if configuration is not None and cfg is not None and configuration.strip() != cfg.strip():
        raise ValueError(f"{where}: --configuration {configuration!r} differs from the file's configuration "
                         f"attribute {cfg!r}; give the file's or none")
    cfg = configuration if configuration is not None else cfg
    if cfg is None:
        raise ValueError(f"{where}: needs its configuration (give --configuration, e.g. 111111,111111, or a "
                         f"'configuration' attribute)")
    ctl = _attr_controller(attrs, where)
    if controller is not None:
        given = parse_controller(controller, "--controller")
        if ctl is not None and not np.allclose(given, ctl, rtol=0, atol=1e-9):
            raise ValueError(f"{where}: --controller {controller!r} differs from the file's controller "
                             f"{ctl!r}; give the file's or none")
        ctl = given
    if ctl is None:
        raise ValueError(f"{where}: needs its controller (give --controller RISE,FALL,HOLD, or a 'controller' "
                         f"attribute)")

    sigma = np.full(3, np.nan)
    for a in range(3):
        if observed[a]:
            s = position_sigma if position_sigma is not None else noise_sigma(t, pos[:, a])
            sigma[a] = max(s if math.isfinite(s) else MIN_POSITION_SIGMA_M, MIN_POSITION_SIGMA_M)
    hs = math.nan
    if heading is not None:
        s = heading_sigma if heading_sigma is not None else noise_sigma(t, heading)
        hs = max(s if math.isfinite(s) else MIN_HEADING_SIGMA_RAD, MIN_HEADING_SIGMA_RAD)
    return SwimTrajectory(str(p), t, pos, observed, heading, cfg.strip(), ctl, sigma, hs)


def load_trajectories(paths: Sequence[str | Path], *, configurations: Sequence[str] | None = None,
                      controllers: Sequence[str] | None = None, plane: str = "xy",
                      position_sigma: float | None = None, heading_sigma: float | None = None) -> list[SwimTrajectory]:
    """Every file checked (see :func:`read_trajectory`); ``configurations``/``controllers``: one for
    all files or one per file, or None."""
    if not paths:
        raise ValueError("calibrate swim needs at least one --data file")
    cfgs = _per_file(configurations, len(paths), "--configuration")
    ctls = _per_file(controllers, len(paths), "--controller")
    return [read_trajectory(p, configuration=c, controller=k, plane=plane, position_sigma=position_sigma,
                            heading_sigma=heading_sigma) for p, c, k in zip(paths, cfgs, ctls)]
