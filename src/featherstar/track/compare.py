"""A tracked run beside a simulated one: paths, speeds and their differences.

The track (``featherstar track swim``'s track.nc) and the simulation (``featherstar swim``'s
trajectory.nc) are compared on the camera's plane (top view x-y, or side view x-z), at the
track's frame times inside the simulated span, after shifting both to start at the same point.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from featherstar.errors import require_choice
from featherstar.figures import pyplot, save_figure
from featherstar.track.link import OK

PLANES = {"xy": (0, 1), "xz": (0, 2)}


def _sim_plane(sim: xr.Dataset, plane: str):
    for name in ("time", "position"):
        if name not in sim.variables:
            raise ValueError(f"simulation has no {name!r}: expected the trajectory.nc of `featherstar swim`")
    t = sim["time"].values
    a, b = PLANES[plane]
    pos = sim["position"].values[:, [a, b]]
    if "velocity_world" in sim:
        vel = sim["velocity_world"].values[:, [a, b]]
    else:
        vel = np.gradient(pos, t, axis=0)
    return t, pos, vel


def compare_swim(track: xr.Dataset, sim: xr.Dataset, plane: str = "xy") -> dict:
    """Differences of ``track`` against ``sim`` on ``plane`` ('xy' top view, 'xz' side view).

    Returns rms_path_deviation_m (RMS distance between the start-aligned paths over the tracked
    frames), mean speeds [m/s] of both over the frames where the track has a speed (in-plane speed
    of the simulation) and their ratio (track / sim), heading changes [deg] (top view: the track's
    marker heading and the simulation's yaw turn, over the same span), the span compared [s] and
    the frame count; plus the aligned paths for plotting (``paths``)."""
    require_choice("--plane", plane, tuple(PLANES))
    ts, ps, vs = _sim_plane(sim, plane)
    t = track["time"].values
    ok = (track["quality"].values == OK) & (t >= ts[0]) & (t <= ts[-1])
    if ok.sum() < 2:
        raise ValueError(f"the track and the simulation overlap in {int(ok.sum())} tracked frames "
                         f"(track {t[0]:.2f}-{t[-1]:.2f} s, simulation {ts[0]:.2f}-{ts[-1]:.2f} s); need 2")
    pt = np.stack([track["x"].values, track["y"].values], axis=1)
    psim = np.stack([np.interp(t, ts, ps[:, k]) for k in range(2)], axis=1)
    vsim = np.stack([np.interp(t, ts, vs[:, k]) for k in range(2)], axis=1)
    first = np.flatnonzero(ok)[0]
    at = pt - pt[first]
    asim = psim - psim[first]
    dev = np.linalg.norm(at - asim, axis=1)[ok]
    speed = track["speed"].values
    both = ok & np.isfinite(speed)
    st = float(np.mean(speed[both])) if both.any() else math.nan
    ss = float(np.mean(np.linalg.norm(vsim, axis=1)[both])) if both.any() else math.nan
    out: dict[str, Any] = {
        "rms_path_deviation_m": float(np.sqrt(np.mean(dev ** 2))),
        "max_path_deviation_m": float(dev.max()),
        "track_mean_speed_m_s": st,
        "sim_mean_speed_m_s": ss,
        "mean_speed_ratio": st / ss if ss > 0 else math.nan,
        "track_heading_change_deg": None,
        "sim_heading_change_deg": None,
        "heading_change_difference_deg": None,
        "compared_from_s": float(t[ok][0]),
        "compared_to_s": float(t[ok][-1]),
        "frames_compared": int(ok.sum()),
        "plane": plane,
    }
    h = track["heading"].values[ok]
    if plane == "xy" and np.isfinite(h).all() and "yaw_turn" in sim:
        yaw = np.degrees(np.interp(t[ok], ts, sim["yaw_turn"].values))
        out.update(track_heading_change_deg=float(h[-1] - h[0]), sim_heading_change_deg=float(yaw[-1] - yaw[0]),
                   heading_change_difference_deg=float((h[-1] - h[0]) - (yaw[-1] - yaw[0])))
    out["paths"] = {"time": t, "track": np.where(ok[:, None], at, np.nan), "sim": asim,
                    "track_speed": np.where(ok, speed, np.nan), "sim_speed": np.linalg.norm(vsim, axis=1)}
    return out


def plot_compare(result: dict, path: Path) -> Path:
    """Both start-aligned paths on one view and both speeds over time, in one figure."""
    plt = pyplot()

    p = result["paths"]
    names = {"xy": ("x", "y"), "xz": ("x", "z")}[result["plane"]]
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.5))
    a.plot(1e3 * p["sim"][:, 0], 1e3 * p["sim"][:, 1], "-", color="tab:gray", lw=2, label="simulated")
    a.plot(1e3 * p["track"][:, 0], 1e3 * p["track"][:, 1], ".", color="tab:red", ms=2, label="tracked")
    a.set_xlabel(f"{names[0]} from start [mm]")
    a.set_ylabel(f"{names[1]} from start [mm]")
    a.set_aspect("equal", adjustable="datalim")
    a.set_title(f"RMS deviation {1e3 * result['rms_path_deviation_m']:.1f} mm")
    a.legend(fontsize=8)
    b.plot(p["time"], 1e3 * p["sim_speed"], color="tab:gray", lw=2, label="simulated (in plane)")
    b.plot(p["time"], 1e3 * p["track_speed"], color="tab:red", label="tracked")
    b.set_xlabel("time [s]")
    b.set_ylabel("speed [mm/s]")
    b.set_title(f"mean speed ratio {result['mean_speed_ratio']:.3f}")
    b.legend(fontsize=8)
    for ax in (a, b):
        ax.grid(alpha=0.3)
    return save_figure(fig, path, dpi=100, format="png")


def _arc_resample(shape: np.ndarray, fractions: np.ndarray) -> np.ndarray:
    """Centrelines (n, m, 2) resampled at arc-length ``fractions`` (k,) of each one's length."""
    seg = np.linalg.norm(np.diff(shape, axis=1), axis=-1)
    s = np.concatenate([np.zeros((len(shape), 1)), np.cumsum(seg, axis=1)], axis=1)
    out = np.full((len(shape), len(fractions), 2), np.nan)
    for i, (si, pi) in enumerate(zip(s, shape)):
        if np.isfinite(pi).all() and si[-1] > 0:
            out[i] = np.stack([np.interp(fractions * si[-1], si, pi[:, k]) for k in range(2)], axis=1)
    return out


def _sim_feather(sim: xr.Dataset):
    for name in ("shape", "frame_time", "period"):
        if name not in sim.variables:
            raise ValueError(f"simulation has no {name!r}: expected the --out file of `featherstar feather thrust`")
    if "design" in sim.dims:
        if sim.sizes["design"] != 1:
            raise ValueError(f"simulation holds {sim.sizes['design']} designs; "
                             "compare one (featherstar feather thrust)")
        sim = sim.isel(design=0)
    shape = sim["shape"].transpose("frame", "node", "axis").values
    good = np.isfinite(shape).all(axis=-1).all(axis=0)   # a batch pads shorter chains with NaN nodes
    return shape[:, good], sim["frame_time"].values, float(sim["period"].values)


def _periodic_interp(phase: np.ndarray, sim_phase: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``values`` (frames, ...) given at ``sim_phase`` (frames,) [cycles, one cycle] at ``phase`` (n,)."""
    order = np.argsort(sim_phase)
    p = np.concatenate([sim_phase[order] - 1, sim_phase[order], sim_phase[order] + 1])
    v = np.concatenate([values[order]] * 3)
    flat = v.reshape(len(p), -1)
    out = np.stack([np.interp(phase % 1.0, p, flat[:, k]) for k in range(flat.shape[1])], axis=1)
    return out.reshape((len(phase),) + values.shape[1:])


def compare_feather(track: xr.Dataset, sim: xr.Dataset, offset_s: float | None = 0.0) -> dict:
    """A tracked feather (``featherstar track feather``'s shape.nc) against a simulated one
    (``featherstar feather thrust --out``): the simulated last cycle, repeated with its period, is
    set at the track's frame times with a stroke starting at video time ``offset_s`` [s] (None:
    the offset that minimises the tip-deflection RMS, searched over one period).

    Returns tip_deflection_rms_m and max, tip_angle_rms_deg (the track's tip angle against the
    simulated tip element's), shape_rms_m (every node, both resampled to the same arc-length
    fractions), both tip-deflection ranges, offset_s, period_s, frames_compared; plus
    ``series`` for plotting."""
    for name in ("shape", "tip_angle", "tip_deflection", "quality"):
        if name not in track:
            raise ValueError(f"track has no {name!r}: expected the shape.nc of `featherstar track feather`")
    shape_s, time_s, period = _sim_feather(sim)
    if not (period > 0 and math.isfinite(period)):
        raise ValueError(f"simulation period must be a finite number > 0 s, got {period!r}")
    t = track["frame_time"].values
    ok = track["quality"].values == OK
    if ok.sum() < 2:
        raise ValueError(f"the track has {int(ok.sum())} frames where the feather was found; need 2")
    sim_phase = (time_s / period) % 1.0
    tip_s = shape_s[:, -1, 1]
    d = shape_s[:, -1] - shape_s[:, -2]
    angle_s = np.arctan2(d[:, 1], d[:, 0])
    tip_t = track["tip_deflection"].values
    if offset_s is None:
        trial = np.linspace(0, period, 200, endpoint=False)
        cost = [np.nanmean((tip_t[ok] - _periodic_interp((t[ok] - o) / period, sim_phase, tip_s)) ** 2)
                for o in trial]
        offset_s = float(trial[int(np.argmin(cost))])
    elif not math.isfinite(offset_s):
        raise ValueError(f"--offset-s must be a finite number of seconds, got {offset_s!r}")
    phase = (t - offset_s) / period
    nodes = track.sizes["node"]
    frac = np.linspace(0, 1, nodes)
    sim_nodes = _periodic_interp(phase, sim_phase, _arc_resample(shape_s, frac))
    tip_sim = _periodic_interp(phase, sim_phase, tip_s)
    ang_sim = _periodic_interp(phase, sim_phase, np.unwrap(angle_s))
    tr_nodes = _arc_resample(track["shape"].transpose("frame", "node", "axis").values, frac)
    e_tip = (tip_t - tip_sim)[ok]
    e_ang = np.degrees(track["tip_angle"].values - ang_sim)[ok]
    e_shape = np.linalg.norm(tr_nodes - sim_nodes, axis=-1)[ok]
    return {
        "tip_deflection_rms_m": float(np.sqrt(np.nanmean(e_tip ** 2))),
        "tip_deflection_max_error_m": float(np.nanmax(np.abs(e_tip))),
        "tip_angle_rms_deg": float(np.sqrt(np.nanmean(e_ang ** 2))),
        "shape_rms_m": float(np.sqrt(np.nanmean(e_shape ** 2))),
        "track_tip_deflection_range_m": [float(np.nanmin(tip_t[ok])), float(np.nanmax(tip_t[ok]))],
        "sim_tip_deflection_range_m": [float(tip_s.min()), float(tip_s.max())],
        "offset_s": float(offset_s),
        "period_s": period,
        "frames_compared": int(ok.sum()),
        "series": {"time": t, "ok": ok, "track_tip": tip_t, "sim_tip": tip_sim,
                   "track_angle": track["tip_angle"].values, "sim_angle": ang_sim, "track_nodes": tr_nodes,
                   "sim_nodes": sim_nodes},
    }


def plot_compare_feather(result: dict, path: Path, shapes: int = 6) -> Path:
    """Tracked (dots) over simulated (lines) centrelines at a few frames, and both tip deflections."""
    plt = pyplot()

    s = result["series"]
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.5))
    idx = np.flatnonzero(s["ok"])
    pick = idx[np.linspace(0, len(idx) - 1, min(shapes, len(idx))).round().astype(int)]
    colours = plt.cm.viridis(np.linspace(0, 1, len(pick)))
    for c, i in zip(colours, pick):
        a.plot(1e3 * s["sim_nodes"][i, :, 0], 1e3 * s["sim_nodes"][i, :, 1], "-", color=c, lw=2)
        a.plot(1e3 * s["track_nodes"][i, :, 0], 1e3 * s["track_nodes"][i, :, 1], "o", color=c, ms=3,
               label=f"t = {s['time'][i]:.2f} s")
    a.set_xlabel("x from the root [mm]")
    a.set_ylabel("z [mm]")
    a.set_aspect("equal", adjustable="datalim")
    a.set_title(f"shapes: lines simulated, dots tracked (RMS {1e3 * result['shape_rms_m']:.2f} mm)")
    a.legend(fontsize=7)
    b.plot(s["time"], 1e3 * s["sim_tip"], color="tab:gray", lw=2, label="simulated")
    b.plot(s["time"], 1e3 * np.where(s["ok"], s["track_tip"], np.nan), ".", color="tab:red", label="tracked")
    b.set_xlabel("time [s]")
    b.set_ylabel("tip deflection [mm]")
    b.set_title(f"tip RMS {1e3 * result['tip_deflection_rms_m']:.2f} mm, "
                f"angle RMS {result['tip_angle_rms_deg']:.2f} deg")
    b.legend(fontsize=8)
    for ax in (a, b):
        ax.grid(alpha=0.3)
    return save_figure(fig, path, dpi=100, format="png")
