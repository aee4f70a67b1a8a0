"""Report section: the video tracker's accuracy on a synthetic video of a simulated swim.

A short free swim of the single ring (one feather shed, resolved thrust, so the speed pulses with
the stroke) is simulated, drawn as a 1280 x 720 top view of a 1 m tank by
:mod:`featherstar.track.render` (body disc with feathers and an ArUco marker, textured and
unevenly lit floor, motion blur, bubbles, sensor noise, H.264), tracked by
:func:`featherstar.track.swim.track_swim`, and the tracked path, speed and heading are set beside
the simulated ones with the errors and issue 10's targets. Needs the ``featherstar[video]`` extra;
without it the section says so and reports nothing else.
"""

from __future__ import annotations

import concurrent.futures
import logging
import math
import os
import tempfile
from pathlib import Path
from typing import TypedDict

import numpy as np
import xarray as xr

from featherstar.report.section import Section

log = logging.getLogger(__name__)

#: Issue 10's targets on a 1280 x 720 view of a 1 m tank.
TARGETS = {"position_rms_m": 2e-3, "mean_speed_rel": 0.02, "heading_deg": 2.0}


class _View(TypedDict):
    """The rendered view, as keyword arguments of :func:`featherstar.track.render.render_swim`."""

    width: int
    height: int
    px_per_m: float


VIEW: _View = {"width": 1280, "height": 720, "px_per_m": 1280.0}
START_M = (0.2, 0.28)        # where the simulated origin is drawn in the view [m]
CONFIGURATION = "011111"     # the single ring with feather 1 shed: a slow turn


def simulate_run(duration: float, model=None) -> xr.Dataset:
    """The simulated swim the video is drawn from: the single ring ``CONFIGURATION``, free,
    horizontal start, attitude-neutral trim, resolved (periodic) thrust; ``model``: a model file
    (featherstar.model.Model) for the feathers and the body, or None."""
    from featherstar.robot.configuration import Configuration
    from featherstar.robot.description import single_ring
    from featherstar.swim.experiments import NEUTRAL_TRIM, model_options, model_robot
    from featherstar.swim.simulate import SwimOptions, swim

    ring = single_ring(model_robot(model), 1)
    return swim(Configuration.parse(ring, CONFIGURATION),
                SwimOptions(duration=duration, thrust="resolved", buoyancy_centre=NEUTRAL_TRIM, sample_dt=0.01,
                            **model_options(model)))


def at_frames(sim: xr.Dataset, fps: float) -> dict[str, np.ndarray]:
    """The simulation at the video's frame times i / fps inside its span: t [s], x, y [m] in the
    view (origin drawn at START_M), heading [rad] (the thrust axis's azimuth, what the marker
    shows), in-plane speed [m/s]."""
    ts = sim["time"].values
    t = np.arange(math.floor((ts[-1] - ts[0]) * fps + 1e-9) + 1) / fps + ts[0]
    p = sim["position"].values
    v = sim["velocity_world"].values
    vx, vy = np.interp(t, ts, v[:, 0]), np.interp(t, ts, v[:, 1])
    return {"t": t, "x": START_M[0] + np.interp(t, ts, p[:, 0]), "y": START_M[1] + np.interp(t, ts, p[:, 1]),
            "heading": np.interp(t, ts, sim["heading"].values), "speed": np.hypot(vx, vy)}


def track_case(sim: xr.Dataset, fps: float, work: Path, out_dir: Path | None = None, seed: int = 0) -> dict:
    """Render ``sim`` at ``fps``, track it and return the errors (and figures in ``out_dir``)."""
    from featherstar.track import render
    from featherstar.track.compare import compare_swim, plot_compare
    from featherstar.track.figures import plot_path_on_frame
    from featherstar.track.scale import from_scale
    from featherstar.track.swim import summary, track_swim
    from featherstar.track.video import probe

    truth = at_frames(sim, fps)
    radius = 0.06   # the ring's slot radius and feather length [m]
    video = work / f"track_synthetic_{fps:g}fps.mp4"
    render.render_swim(video, truth["t"] - truth["t"][0], truth["x"], truth["y"], truth["heading"], truth["speed"],
                       fps=fps, body_r=radius, feather_l=0.12, seed=seed, **VIEW)
    ds = track_swim(video, from_scale(VIEW["px_per_m"]))
    s = summary(ds)
    ok = ds["quality"].values == 0
    f = ds["frame"].values[ok]
    err = np.hypot(ds["x"].values[ok] - truth["x"][f], ds["y"].values[ok] - truth["y"][f])
    h_err = ds["heading"].values[ok] - np.degrees(truth["heading"][f])
    speed = ds["speed"].values
    both = ok & np.isfinite(speed)
    sim_speed = float(np.mean(truth["speed"][ds["frame"].values[both]]))
    track_speed = float(np.mean(speed[both]))
    cmp = compare_swim(ds, sim)
    sim_change = float(np.degrees(truth["heading"][f[-1]] - truth["heading"][f[0]]))
    out = {
        "fps": fps, "frames": s["frames"], "frames_lost": s["frames_lost"], "detector": s["detector"],
        "duration_s": s["duration_s"],
        "sim_final_position_m": [float(truth["x"][f[-1]]), float(truth["y"][f[-1]])],
        "track_final_position_m": s["final_position_m"],
        "position_rms_m": float(np.sqrt(np.mean(err ** 2))), "position_max_m": float(err.max()),
        "rms_path_deviation_m": cmp["rms_path_deviation_m"],
        "sim_mean_speed_m_s": sim_speed, "track_mean_speed_m_s": track_speed,
        "mean_speed_error": track_speed / sim_speed - 1,
        "sim_heading_change_deg": sim_change, "track_heading_change_deg": s["heading_change_deg"],
        "heading_change_error_deg": s["heading_change_deg"] - sim_change,
        "heading_rms_deg": float(np.sqrt(np.mean(h_err ** 2))), "heading_max_deg": float(np.abs(h_err).max()),
        "savgol_window_s": s["savgol_window_s"],
    }
    out["within_targets"] = bool(out["position_rms_m"] <= TARGETS["position_rms_m"]
                                 and abs(out["mean_speed_error"]) <= TARGETS["mean_speed_rel"]
                                 and abs(out["heading_change_error_deg"]) <= TARGETS["heading_deg"]
                                 and out["heading_rms_deg"] <= TARGETS["heading_deg"] and out["frames_lost"] == 0)
    if out_dir is not None:
        _, first = probe(video)
        plot_path_on_frame(ds, first, out_dir / "track_path.png")
        plot_compare(cmp, out_dir / "track_compare.png")
    return out


def _table(cases: list[dict]) -> str:
    head = " | ".join(f"{c['fps']:g} fps: simulated / tracked / error" for c in cases)
    rows = [f"| quantity | {head} | target |", "|---|" + "---|" * len(cases) + "---|"]

    def row(name, cells, target):
        rows.append(f"| {name} | " + " | ".join(cells) + f" | {target} |")

    row("final position x, y [mm]", [f"{1e3 * c['sim_final_position_m'][0]:.1f}, "
                                     f"{1e3 * c['sim_final_position_m'][1]:.1f}"
                                     f" / {1e3 * c['track_final_position_m'][0]:.1f}, "
                                     f"{1e3 * c['track_final_position_m'][1]:.1f} / "
                                     f"{1e3 * math.dist(c['sim_final_position_m'], c['track_final_position_m']):.3f} mm"
                                     for c in cases], "")
    row("position, every frame: RMS (max) error", [f"- / - / {1e3 * c['position_rms_m']:.3f} "
                                                   f"({1e3 * c['position_max_m']:.3f}) mm" for c in cases],
        f"<= {1e3 * TARGETS['position_rms_m']:g} mm")
    row("path after aligning the start: RMS deviation", [f"- / - / {1e3 * c['rms_path_deviation_m']:.3f} mm"
                                                         for c in cases], "")
    row("mean speed [mm/s]", [f"{1e3 * c['sim_mean_speed_m_s']:.2f} / {1e3 * c['track_mean_speed_m_s']:.2f} / "
                              f"{100 * c['mean_speed_error']:+.2f} %" for c in cases],
        f"within {100 * TARGETS['mean_speed_rel']:g} %")
    row("heading change [deg]", [f"{c['sim_heading_change_deg']:.2f} / {c['track_heading_change_deg']:.2f} / "
                                 f"{c['heading_change_error_deg']:+.2f}" for c in cases],
        f"within {TARGETS['heading_deg']:g} deg")
    row("heading, every frame: RMS (max) error [deg]",
        [f"- / - / {c['heading_rms_deg']:.2f} ({c['heading_max_deg']:.2f})" for c in cases],
        f"within {TARGETS['heading_deg']:g} deg")
    row("frames lost", [f"- / {c['frames_lost']} of {c['frames']} / -" for c in cases], "0")
    return "\n".join(rows)


def reproduce_section(out_dir: Path, quick: bool, model=None) -> Section:
    """The tracker's accuracy section of ``featherstar reproduce``: figures in ``out_dir``;
    ``model``: the model file the simulated swim (the video's truth) runs on, or None."""
    from featherstar.track import require

    title = "Measuring swims from video: the tracker on a simulated run"
    out_dir = Path(out_dir)
    try:
        for module in ("cv2", "imageio_ffmpeg"):
            require(module)
    except ImportError as exc:
        log.warning("track section skipped: %s", exc)
        return Section(title, f"Not run: {exc}. `featherstar track` needs the video extra.",
                       {"skipped": str(exc)})
    duration = 4.0 if quick else 10.0
    rates = (30.0,) if quick else (30.0, 60.0)
    sim = simulate_run(duration, model)
    with tempfile.TemporaryDirectory(prefix="featherstar-track-") as tmp:
        # The cases are independent (own seed, own video) and their work is OpenCV's and numpy's,
        # which let go of the GIL: one thread each runs them side by side on the cores, with the
        # same numbers as one after the other. Only the first case draws figures (pyplot is not
        # thread-safe; the other thread draws nothing).
        with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, min(len(rates), os.cpu_count() or 1))) as pool:
            futures = [pool.submit(track_case, sim, fps, Path(tmp), out_dir if k == 0 else None, seed=k)
                       for k, fps in enumerate(rates)]
            cases = [f.result() for f in futures]
    ok = all(c["within_targets"] for c in cases)
    md = f"""
The tracker (`featherstar track swim`, `docs/track.md`) measured on a video with known truth: a
{duration:g} s free swim of the single ring {CONFIGURATION} (resolved thrust: the speed pulses with
each stroke) from `featherstar.swim`, drawn by `featherstar.track.render` as a
{VIEW['width']} x {VIEW['height']} top view of a 1 m tank ({VIEW['px_per_m']:g} px/m): body disc
with feathers, ArUco marker, textured and unevenly lit floor, motion blur, bubbles,
sensor noise, H.264. Tracked with the defaults (ArUco, plain `--scale`, Savitzky-Golay speed over
{cases[0]['savgol_window_s']:.2f} s); the simulated speed is the in-plane speed at the frames where
the track has one, the heading the thrust axis's azimuth (what the marker shows). Errors against
issue 10's targets: **{'all within' if ok else 'NOT all within'}**.

{_table(cases)}

![tracked path over the first frame](track_path.png)

![tracked and simulated paths and speeds](track_compare.png)

The tracked speed is smoothed over the window, so it follows the stroke's pulses only in part;
its time mean is what is compared. A real video adds what is not drawn here: lens distortion
(`--calibration`), refraction at the water surface, a marker tilted by the robot's roll.
"""
    return Section(title, md, {"cases": cases, "targets": TARGETS, "within_targets": ok,
                               "configuration": CONFIGURATION, "duration_s": duration})
