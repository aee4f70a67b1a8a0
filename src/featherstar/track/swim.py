"""Track a swim: detect per frame, link, convert to metres, smooth for speed -> a Dataset over time.

``track_swim(path, scale, options)`` returns the track (see :func:`to_dataset`); ``summary`` gives
the numbers in the keys of ``featherstar swim`` plus how many frames were lost and why.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from featherstar.errors import require_choice, require_nonnegative, require_positive
from featherstar.track import link as linking
from featherstar.track import require
from featherstar.track.choices import DETECTORS
from featherstar.track.detect import (
    BlobParams,
    aruco_detector,
    background,
    detect_aruco,
    detect_blob,
)
from featherstar.track.events import event_list
from featherstar.track.scale import PlaneScale
from featherstar.track.smooth import savgol_velocity, window_frames
from featherstar.track.video import frames, probe

if TYPE_CHECKING:  # xarray is imported where the Dataset is built, so the CLI parser stays light
    import xarray as xr

log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class SwimTrackOptions:
    """How to track a swim.

    detector: 'aruco', 'blob' or 'auto' (ArUco if a marker is seen within ``probe_s`` [s]).
    dictionary / marker_id: the ArUco markers looked for; None follows the first id seen.
    start_at: video time [s] that becomes t = 0; earlier frames are skipped.
    window_s: Savitzky-Golay window [s] (rounded to an odd frame count), ``polyorder`` its order.
    max_speed_m_s: fastest plausible robot speed [m/s]; a farther jump is flagged, not followed.
    background_frames: frames spread over the video for the blob detector's background.
    """

    detector: str = "auto"
    dictionary: str = "4x4_50"
    marker_id: int | None = None
    start_at: float = 0.0
    window_s: float = 0.5
    polyorder: int = 2
    max_speed_m_s: float = 1.0
    probe_s: float = 2.0
    background_frames: int = 60
    blob: BlobParams = dataclasses.field(default_factory=BlobParams)

    def __post_init__(self) -> None:
        require_choice("--detector", self.detector, DETECTORS)
        require_nonnegative("--start-at", self.start_at, "s")
        require_positive("smoothing window", self.window_s, "s")
        require_positive("max speed", self.max_speed_m_s, "m/s")
        require_positive("probe time", self.probe_s, "s")


def _no_marker_message(path, options: SwimTrackOptions) -> str:
    return (f"no ArUco marker ({options.dictionary}) in the first {options.probe_s:.1f} s of {path}; "
            "using the blob detector (no heading)")


def _background(path, options: SwimTrackOptions, frame_count: int):
    cv2 = require("cv2")
    step = max(1, frame_count // options.background_frames)
    grays = [cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) for _, _, f in frames(path, options.start_at, step)]
    return background(grays)


def detect_all(path: str | Path, detector: str, options: SwimTrackOptions,
               progress: Callable[[int, int], None] | None = None):
    """Candidates of every frame: (frame indices (n,), times (n,) [s], list of CANDIDATE arrays,
    the detector used). 'auto' runs ArUco and switches to the blob detector (logged) when no
    marker was seen within ``options.probe_s`` [s]."""
    cv2 = require("cv2")
    info, _ = probe(path)
    auto = detector == "auto"
    if detector in ("aruco", "auto"):
        det = aruco_detector(options.dictionary)

        def find(g: np.ndarray) -> np.ndarray:
            return detect_aruco(g, det)
    else:
        bg = _background(path, options, info.frame_count)

        def find(g: np.ndarray) -> np.ndarray:
            return detect_blob(g, bg, options.blob)
    idx, times, cands = [], [], []
    seen = False
    for i, t, frame in frames(path, options.start_at):
        if auto and not seen and t > options.probe_s:
            log.warning(_no_marker_message(path, options))
            return detect_all(path, "blob", options, progress)
        idx.append(i)
        times.append(t)
        cands.append(find(cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)))
        seen = seen or bool(len(cands[-1]))
        if progress:
            progress(len(idx), info.frame_count)
    if not idx:
        raise ValueError(f"video {str(path)!r} has no frames after --start-at {options.start_at} s")
    if auto and not seen:  # a video shorter than the probe time
        log.warning(_no_marker_message(path, options))
        return detect_all(path, "blob", options, progress)
    return np.array(idx), np.array(times), cands, ("blob" if detector == "blob" else "aruco")


def frame_interval(times: np.ndarray) -> float:
    """Median interval [s] of the time stamps (n,); warns when they are uneven by more than 5 %."""
    if len(times) < 2:
        raise ValueError(f"a track needs at least 2 frames, got {len(times)}")
    d = np.diff(times)
    dt = float(np.median(d))
    if not dt > 0:
        raise ValueError(f"video time stamps do not increase (median interval {dt} s)")
    if np.abs(d - dt).max() > 0.05 * dt:
        log.warning("frame intervals vary from %.4f to %.4f s; speed uses the median %.4f s", d.min(), d.max(), dt)
    return dt


def track_swim(path: str | Path, scale: PlaneScale, options: SwimTrackOptions | None = None,
               progress: Callable[[int, int], None] | None = None) -> xr.Dataset:
    """Track the robot in ``path``; returns :func:`to_dataset`'s Dataset. ValueError when the
    video is unreadable or the robot is found in no frame."""
    options = options or SwimTrackOptions()
    info, _ = probe(path)
    scale.check_frame(info.width, info.height, f"video {str(path)!r}")
    idx, times, cands, detector = detect_all(path, options.detector, options, progress)
    dt = frame_interval(times)
    max_step = options.max_speed_m_s * scale.px_per_m * dt
    track = linking.link(cands, max_step, options.marker_id)
    n_ok = int(np.sum(track.quality == linking.OK))
    if n_ok == 0:
        what = f"ArUco marker ({options.dictionary})" if detector == "aruco" else "dark blob"
        raise ValueError(f"no {what} was tracked in any of the {len(idx)} frames of {str(path)!r}"
                         + ("; try --detector blob" if detector == "aruco" else ""))
    ds = to_dataset(track, idx, times, dt, scale, info.height, detector, options)
    ds.attrs["video"] = str(path)
    lost = len(idx) - n_ok
    if lost:
        log.warning("robot not tracked in %d of %d frames (%s); they are NaN and flagged in the track",
                    lost, len(idx), ", ".join(f"{k} {v}" for k, v in _lost_by_reason(ds).items() if v))
    return ds


def to_dataset(track: linking.Linked, idx, times, dt: float, scale: PlaneScale, height: int, detector: str,
               options: SwimTrackOptions) -> xr.Dataset:
    """The track as a Dataset over ``time`` [s]: x, y [m] on the plane, heading [deg] (unwrapped
    over tracked frames; NaN for a blob), vx, vy, speed [m/s] (Savitzky-Golay), u, v [px], the
    video's frame index and ``quality`` (0 ok, 1 lost, 2 jump, 3 edge)."""
    import xarray as xr

    x, y = scale.to_world(track.u, track.v, height)
    ok = track.quality == linking.OK
    heading = np.full(len(x), np.nan)
    if detector == "aruco":
        h = scale.heading_to_world(track.u, track.v, track.angle_px, height)
        heading[ok] = np.degrees(np.unwrap(h[ok]))
    w = window_frames(options.window_s, dt, options.polyorder)
    vel = savgol_velocity(x, y, dt, w, options.polyorder)
    ds = xr.Dataset(
        data_vars={
            "x": ("time", x, {"units": "m", "long_name": "position on the plane, right"}),
            "y": ("time", y, {"units": "m", "long_name": "position on the plane, up the image"}),
            "heading": ("time", heading, {"units": "deg", "long_name": "marker x axis, counter-clockwise from +x"}),
            "vx": ("time", vel.vx, {"units": "m/s", "long_name": "velocity along the image x axis"}),
            "vy": ("time", vel.vy, {"units": "m/s", "long_name": "velocity along the image y axis"}),
            "speed": ("time", vel.speed, {"units": "m/s", "long_name": "Savitzky-Golay speed",
                                       "window_frames": vel.window, "window_s": vel.window * dt,
                                       "polyorder": vel.polyorder}),
            "u": ("time", track.u, {"units": "px", "long_name": "image column of the centre"}),
            "v": ("time", track.v, {"units": "px", "long_name": "image row of the centre"}),
            "size": ("time", track.size_px, {"units": "px", "long_name": "marker side or blob diameter"}),
            "frame": ("time", np.asarray(idx, np.int64), {"units": "1", "long_name": "frame index in the video"}),
            "quality": ("time", track.quality, {"units": "1", "long_name": "quality flag of the frame's position",
                                                "flag_values": np.arange(4, dtype=np.int8),
                                                "flag_meanings": linking.FLAG_MEANINGS}),
        },
        coords={"time": ("time", np.asarray(times, float), {"units": "s", "long_name": "video time less start_at"})},
        attrs={"detector": detector, "marker_id": int(track.marker_id), "dictionary": options.dictionary,
                   **scale.attrs(), "start_at_s": float(options.start_at),
                   "frame_interval_s": float(dt), "savgol_window_frames": int(vel.window),
                   "savgol_window_s": float(vel.window * dt), "savgol_polyorder": int(vel.polyorder),
                   "frames_lost": int(np.sum(~ok)), "frame_height_px": int(height)},
    )
    return ds


def _lost_by_reason(ds: xr.Dataset) -> dict[str, int]:
    q = ds["quality"].values
    names = linking.FLAG_MEANINGS.split()
    return {names[k]: int(np.sum(q == k)) for k in range(1, len(names))}


def summary(ds: xr.Dataset) -> dict:
    """The track's numbers in ``featherstar swim``'s keys: final_position_m ([x, y] of the last
    tracked frame), mean_speed_m_s (time mean of the smoothed speed where it is defined; a path
    length of raw positions would count their noise as distance), heading_change_deg (last less
    first tracked heading; None for a blob), duration_s (first to last frame); plus frames,
    frames_lost and their reasons, the detector and smoothing used, and the events of an
    ``--events-log`` on the track's time axis (:func:`featherstar.track.events.event_list`)."""
    ok = ds["quality"].values == linking.OK
    t = ds["time"].values
    x, y, h = ds["x"].values, ds["y"].values, ds["heading"].values
    last = np.flatnonzero(ok)[-1]
    hv = h[ok]
    speed = ds["speed"].values
    return {
        "final_position_m": [float(x[last]), float(y[last])],
        "initial_position_m": [float(x[ok][0]), float(y[ok][0])],
        "mean_speed_m_s": float(np.nanmean(speed)) if np.isfinite(speed).any() else None,
        "heading_change_deg": float(hv[-1] - hv[0]) if np.isfinite(hv).all() and len(hv) else None,
        "duration_s": float(t[-1] - t[0]),
        "frames": len(t),
        "frames_lost": int(np.sum(~ok)),
        "frames_lost_by_reason": _lost_by_reason(ds),
        "detector": ds.attrs["detector"],
        "marker_id": ds.attrs["marker_id"],
        "scale_px_per_m": ds.attrs["scale_px_per_m"],
        "scale_method": ds.attrs["scale_method"],
        "savgol_window_s": ds.attrs["savgol_window_s"],
        "savgol_window_frames": ds.attrs["savgol_window_frames"],
        "events": event_list(ds),
    }
