"""A tracked run beside a simulated one: paths, speeds and their differences.

The track (``featherstar track swim``'s track.nc) and the simulation (``featherstar swim``'s
trajectory.nc) are compared on the camera's plane (top view x-y, or side view x-z), at the
track's frame times inside the simulated span, after shifting both to start at the same point.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import xarray as xr

from featherstar.errors import require_choice
from featherstar.io import atomic_path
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
    out = {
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
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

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
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)
    return path
