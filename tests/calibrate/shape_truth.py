"""Known truths for shape fits: a side-view video's feather track made from a direct simulation
at a chosen truth, with a video's defects, written as ``track feather``'s shape.nc or as CSV.

Independent of the fit's predictor (``calibrate.predict``): the truth's last cycle is read from
``simulate``'s Dataset, set on the video clock by linear interpolation in time (the truth is
simulated at TRUTH_SAMPLES per cycle, 4x the fit's 100, so that interpolation is not what the fit
has to match), resampled to evenly spaced arc length along its own polyline as the tracker does,
given pixel-scale Gaussian noise, with frames dropped, some flagged lost (NaN), and cut to a few
cycles starting at an arbitrary point of the stroke.
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from featherstar.feather import FeatherParams, SimulationOptions, simulate
from featherstar.stroke import Stroke

#: The truth's output samples per cycle (the fit uses 100).
TRUTH_SAMPLES = 400
#: The video: frames per second and scale (640 px over 0.32 m, as the tracker's tests).
FPS = 60.0
PX_PER_M = 2000.0
#: The tracker's nodes along the centreline.
NODES = 12


def truth_cycle(width_mm: float, length_mm: float, stroke: Stroke, modulus_gpa: float, cycles: int,
                drag_scale: float = 1.0, samples: int = TRUTH_SAMPLES):
    """The truth's last cycle: (times [s] from the stroke's start modulo the period, shapes (S, N+2, 2) [m],
    period [s], mean thrust [N])."""
    f = FeatherParams.from_mm(width_mm, length_mm, youngs_modulus=modulus_gpa * 1e9, drag_scale=drag_scale)
    ds = simulate(f, stroke, SimulationOptions(cycles=cycles, samples_per_cycle=samples))
    period = float(ds.period.values)
    t = np.asarray(ds.frame_time.values) % period
    order = np.argsort(t)
    return t[order], np.asarray(ds.shape.values)[order], period, float(ds.mean_thrust.values)


def _even_arc(poly: np.ndarray, nodes: int) -> np.ndarray:
    """(..., P, 2) polylines -> (..., nodes, 2) points evenly spaced in arc length."""
    seg = np.linalg.norm(np.diff(poly, axis=-2), axis=-1)
    s = np.concatenate([np.zeros(seg.shape[:-1] + (1,)), np.cumsum(seg, axis=-1)], axis=-1)
    out = np.empty(poly.shape[:-2] + (nodes, 2))
    for idx in np.ndindex(poly.shape[:-2]):
        target = np.linspace(0, s[idx][-1], nodes)
        for k in range(2):
            out[idx + (slice(None), k)] = np.interp(target, s[idx], poly[idx + (slice(None), k)])
    return out


def video_track(width_mm=40.0, length_mm=120.0, stroke=Stroke(0.1, 0.5, 0.0), modulus_gpa=1.9, *, cycles=4,
                drag_scale=1.0, start_s=0.23, duration_cycles=2.5, fps=FPS, noise_px=0.5, drop=0.1, lost=0.05,
                seed=0, samples=TRUTH_SAMPLES, on_samples=False):
    """A shape.nc-like Dataset of the truth on a video clock.

    The stroke began at video time ``start_s`` (mod the period); frames from 0 for
    ``duration_cycles`` periods at ``fps``; a fraction ``drop`` of frames missing, ``lost`` flagged
    lost with NaN; Gaussian noise ``noise_px`` pixels per coordinate at PX_PER_M. ``noise_px=0``,
    ``drop=lost=0`` and ``on_samples`` (frames at the truth's own sample times, ``start_s`` 0, for
    ``duration_cycles`` whole periods) give the noise-free aligned closed loop.
    """
    rng = np.random.default_rng(seed)
    t_sim, shapes, period, _ = truth_cycle(width_mm, length_mm, stroke, modulus_gpa, cycles, drag_scale, samples)
    if on_samples:
        times = np.concatenate([t_sim + c * period for c in range(int(duration_cycles))])
        start_s = 0.0
    else:
        times = np.arange(int(math.floor(duration_cycles * period * fps))) / fps
    times = times[rng.random(len(times)) >= drop]
    n = len(times)
    phase_t = np.mod(times - start_s, period)
    tp = np.concatenate([t_sim - period, t_sim, t_sim + period])
    sp = np.concatenate([shapes] * 3)
    flat = sp.reshape(len(tp), -1)
    poly = np.stack([np.interp(phase_t, tp, flat[:, j]) for j in range(flat.shape[1])], axis=1)
    poly = poly.reshape((len(times),) + shapes.shape[1:])
    pts = _even_arc(poly, NODES)
    sigma = noise_px / PX_PER_M
    pts = pts + sigma * rng.standard_normal(pts.shape)
    pts[:, 0] = 0.0  # the tracker's origin is the root it was given
    quality = np.zeros(len(times), np.int8)
    quality[rng.random(len(times)) < lost] = 1
    pts[quality == 1] = np.nan
    d = pts[:, -1] - pts[:, -2]
    e = poly[:, -1] - poly[:, -2]  # the chain's tip element, what a tip-angle CSV gives
    le = length_mm * 1e-3 / (shapes.shape[1] - 2)
    tip_el = np.arctan2(e[:, 1], e[:, 0]) + math.sqrt(2) * sigma / (0.5 * le) * rng.standard_normal(n)
    tip_el[quality == 1] = np.nan
    return xr.Dataset(
        {"shape": (("frame", "node", "axis"), pts, {"units": "m"}),
         "tip_angle": ("frame", np.arctan2(d[:, 1], d[:, 0]), {"units": "rad"}),
         "tip_deflection": ("frame", pts[:, -1, 1], {"units": "m"}),
         "tip_element_angle": ("frame", tip_el, {"units": "rad"}),
         "length": ("frame", np.where(quality == 0, length_mm * 1e-3, np.nan), {"units": "m"}),
         "quality": ("frame", quality)},
        coords={"frame": np.arange(len(times)), "node": np.arange(NODES), "axis": ["x", "z"],
                "frame_time": ("frame", times, {"units": "s"})},
        attrs={"width_mm": width_mm, "length_mm": length_mm, "rise_s": stroke.rise, "fall_s": stroke.fall,
               "hold_s": stroke.hold, "amplitude_deg": math.degrees(stroke.amplitude),
               "scale_px_per_m": PX_PER_M, "truth_start_s": float(start_s % period)})


def write_nc(ds: xr.Dataset, path, design_attrs: bool = True):
    ds = ds.drop_vars("tip_element_angle")
    if not design_attrs:
        for k in ("width_mm", "length_mm", "rise_s", "fall_s", "hold_s", "amplitude_deg"):
            ds.attrs.pop(k, None)
    ds.to_netcdf(path, engine="h5netcdf")
    return path


def write_shape_csv(ds: xr.Dataset, path, sigma_m: float | None = None, arc: str = "s_m"):
    """Long CSV: time_s, s_m (or node), x_m, z_m[, sigma_m], one row per tracked point."""
    cols = ["time_s", arc, "x_m", "z_m"] + (["sigma_m"] if sigma_m is not None else [])
    lines = [",".join(cols)]
    shape = ds["shape"].values
    nodes = shape.shape[1]
    for k, t in enumerate(ds["frame_time"].values):
        if ds["quality"].values[k] != 0:
            continue
        for j in range(nodes):
            s = j / (nodes - 1) * float(ds["length"].values[k]) if arc == "s_m" else j
            row = [repr(float(t)), repr(float(s)) if arc == "s_m" else str(j), repr(float(shape[k, j, 0])),
                   repr(float(shape[k, j, 1]))] + ([repr(sigma_m)] if sigma_m is not None else [])
            lines.append(",".join(row))
    path.write_text("\n".join(lines) + "\n")
    return path


def write_tip_csv(ds: xr.Dataset, path, sigma_rad: float | None = None):
    cols = ["time_s", "tip_angle_rad"] + (["tip_angle_sigma_rad"] if sigma_rad is not None else [])
    lines = [",".join(cols)]
    for t, a, q in zip(ds["frame_time"].values, ds["tip_element_angle"].values, ds["quality"].values):
        if q == 0:
            lines.append(",".join([repr(float(t)), repr(float(a))] + ([repr(sigma_rad)] if sigma_rad else [])))
    path.write_text("\n".join(lines) + "\n")
    return path
