"""Track a feather from a side view: segment, skeletonise, order from the root, resample.

``track_feather(path, scale, root_px)`` returns, per frame, the centreline at ``nodes`` points
evenly spaced in arc length from the root, (frame, node, axis) [m] in the feather's root frame
(x along the rest direction, z up), with the tip angle and tip deflection -- the layout of the
``shape`` that ``featherstar feather thrust --out`` writes, so the two overlay directly.

Per frame: dark pixels (Otsu threshold) -> the connected part nearest the root -> scikit-image
skeleton -> the longest skeleton path from the pixel nearest the root -> extended at the tip
along its tangent to the end of the segmented feather less half its width (a skeleton stops
short of a rounded end) -> smoothed and resampled to arc length.
"""

from __future__ import annotations

import dataclasses
import logging
from collections import deque
from collections.abc import Callable
from pathlib import Path

import numpy as np
import xarray as xr

from featherstar.errors import require_int_at_least
from featherstar.track import require
from featherstar.track.link import FLAG_MEANINGS, LOST, OK
from featherstar.track.scale import PlaneScale
from featherstar.track.video import frames, probe

log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class FeatherTrackOptions:
    """nodes: points along the centreline (>= 3); direction: +1 if the feather points to the
    right of its root in the image at rest, -1 to the left; start_at: video time that becomes 0 [s];
    min_length_px: a centreline shorter than this [px] counts as not found."""

    nodes: int = 12
    direction: int = 1
    start_at: float = 0.0
    min_length_px: float = 20.0

    def __post_init__(self) -> None:
        require_int_at_least("--nodes", self.nodes, 3)
        if self.direction not in (1, -1):
            raise ValueError(f"direction must be +1 or -1, got {self.direction!r}")


def segment(gray: np.ndarray, root_px: tuple[float, float], max_width_px: int = 15) -> np.ndarray | None:
    """(H, W) bool mask of the dark object nearest ``root_px`` (u, v) [px], or None.

    A black-hat (closing less the image) with a square of ``max_width_px`` keeps dark structures
    thinner than that and drops uneven lighting; Otsu's threshold then separates the feather."""
    cv2 = require("cv2")
    measure = require("skimage.measure")
    k = cv2.getStructuringElement(cv2.MORPH_RECT, (max_width_px, max_width_px))
    hat = cv2.morphologyEx(cv2.GaussianBlur(gray, (3, 3), 0), cv2.MORPH_BLACKHAT, k)
    _, mask = cv2.threshold(hat, 0, 1, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    labels = measure.label(mask.astype(bool), connectivity=2)
    if labels.max() == 0:
        return None
    ys, xs = np.nonzero(labels)
    k = np.argmin((xs - root_px[0]) ** 2 + (ys - root_px[1]) ** 2)
    return labels == labels[ys[k], xs[k]]


def centreline_px(mask: np.ndarray, root_px: tuple[float, float]) -> np.ndarray | None:
    """(m, 2) ordered points (u, v) [px] from the root to the tip of ``mask``'s skeleton, with
    the root point first and the tip extended to the end of the mask; None if no path."""
    cv2 = require("cv2")
    morphology = require("skimage.morphology")
    skel = morphology.skeletonize(mask)
    ys, xs = np.nonzero(skel)
    if len(xs) < 2:
        return None
    index = {(y, x): i for i, (y, x) in enumerate(zip(ys, xs))}
    start = int(np.argmin((xs - root_px[0]) ** 2 + (ys - root_px[1]) ** 2))
    parent = np.full(len(xs), -1)
    dist = np.full(len(xs), -1)
    dist[start] = 0
    queue = deque([start])
    while queue:  # breadth-first over 8-connected skeleton pixels; the farthest is the tip
        i = queue.popleft()
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                j = index.get((ys[i] + dy, xs[i] + dx))
                if j is not None and dist[j] < 0:
                    dist[j] = dist[i] + 1
                    parent[j] = i
                    queue.append(j)
    path = [int(np.argmax(dist))]
    while parent[path[-1]] >= 0:
        path.append(int(parent[path[-1]]))
    pts = np.stack([xs[path[::-1]], ys[path[::-1]]], axis=1).astype(float)
    # extend the tip along its tangent to the mask's end, less half the feather's width
    edt = cv2.distanceTransform(mask.astype(np.uint8), cv2.DIST_L2, 5)
    half_width = float(np.median(edt[ys[path], xs[path]]))
    tail = pts[-min(len(pts), 8):]
    d = tail[-1] - tail[0]
    if np.hypot(*d) > 0:
        d /= np.hypot(*d)
        step = 0.0
        h, w = mask.shape
        while True:
            p = tail[-1] + (step + 0.5) * d
            u, v = round(p[0]), round(p[1])
            if not (0 <= u < w and 0 <= v < h and mask[v, u]):
                break
            step += 0.5
        ext = step - half_width + 0.5
        if ext > 0:
            pts = np.vstack([pts, tail[-1] + ext * d])
    return np.vstack([np.asarray(root_px, float), pts])


def resample(pts: np.ndarray, nodes: int, smooth_px: float = 3.0) -> tuple[np.ndarray, float]:
    """``nodes`` points (nodes, 2) evenly spaced in arc length along polyline ``pts`` (m, 2)
    (first smoothed by a moving average over about ``smooth_px`` pixels, ends kept), and its length."""
    seg = np.hypot(*np.diff(pts, axis=0).T)
    s = np.concatenate([[0], np.cumsum(seg)])
    fine = np.arange(0, s[-1], 0.5)
    fine = np.append(fine, s[-1]) if fine[-1] < s[-1] else fine
    p = np.stack([np.interp(fine, s, pts[:, k]) for k in range(2)], axis=1)
    k = max(1, round(smooth_px / 0.5))
    if len(p) > 2 * k + 1:
        ker = np.ones(2 * k + 1) / (2 * k + 1)
        inner = np.stack([np.convolve(p[:, j], ker, mode="valid") for j in range(2)], axis=1)
        p = np.vstack([p[:1], inner, p[-1:]])
    seg = np.hypot(*np.diff(p, axis=0).T)
    s = np.concatenate([[0], np.cumsum(seg)])
    target = np.linspace(0, s[-1], nodes)
    return np.stack([np.interp(target, s, p[:, k]) for k in range(2)], axis=1), float(s[-1])


def track_feather(path: str | Path, scale: PlaneScale, root_px: tuple[float, float],
                  options: FeatherTrackOptions | None = None,
                  progress: Callable[[int, int], None] | None = None) -> xr.Dataset:
    """The feather's centreline in every frame of ``path`` as a Dataset: ``shape`` (frame, node,
    axis) [m] in the root frame (x along the rest direction, z up), ``tip_angle`` [rad] (of the
    last segment, positive up), ``tip_deflection`` [m] (z of the tip), ``length`` [m] (arc
    length seen), ``quality`` per frame; coordinate ``frame_time`` [s]."""
    cv2 = require("cv2")
    options = options or FeatherTrackOptions()
    info, _ = probe(path)
    u0, v0 = (float(root_px[0]), float(root_px[1]))
    if not (0 <= u0 < info.width and 0 <= v0 < info.height):
        raise ValueError(f"--root {u0:g},{v0:g} is outside the {info.width} x {info.height} frame")
    times, idx, shapes, quality, lengths = [], [], [], [], []
    for i, t, frame in frames(path, options.start_at):
        gray = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
        mask = segment(gray, (u0, v0))
        line = centreline_px(mask, (u0, v0)) if mask is not None else None
        shape = np.full((options.nodes, 2), np.nan)
        length = np.nan
        q = LOST
        if line is not None:
            pts, length_px = resample(line, options.nodes)
            if length_px >= options.min_length_px:
                x, z = scale.to_world(pts[:, 0], pts[:, 1], info.height)
                rx, rz = scale.to_world(np.array([u0]), np.array([v0]), info.height)
                shape = np.stack([options.direction * (x - rx), z - rz], axis=1)
                length = length_px / scale.px_per_m
                q = OK
        times.append(t)
        idx.append(i)
        shapes.append(shape)
        quality.append(q)
        lengths.append(length)
        if progress:
            progress(len(idx), info.frame_count)
    if not idx:
        raise ValueError(f"video {str(path)!r} has no frames after --start-at {options.start_at} s")
    shape = np.stack(shapes)
    d = shape[:, -1] - shape[:, -2]
    flags = np.array(quality, np.int8)
    if not (flags == OK).any():
        raise ValueError(f"no feather was found next to --root {u0:g},{v0:g} in any of the {len(idx)} frames")
    lost = int((flags != OK).sum())
    if lost:
        log.warning("feather not found in %d of %d frames; they are NaN and flagged", lost, len(idx))
    return xr.Dataset(
        data_vars={
            "shape": (("frame", "node", "axis"), shape, {"units": "m", "long_name": "centreline, root frame"}),
            "tip_angle": ("frame", np.arctan2(d[:, 1], d[:, 0]),
                          {"units": "rad", "long_name": "tip angle, up positive"}),
            "tip_deflection": ("frame", shape[:, -1, 1], {"units": "m", "long_name": "tip height above the root"}),
            "length": ("frame", np.array(lengths), {"units": "m", "long_name": "arc length seen"}),
            "video_frame": ("frame", np.array(idx, np.int64), {"units": "1", "long_name": "frame index in the video"}),
            "quality": ("frame", flags, {"units": "1", "long_name": "quality flag of the frame's centreline",
                                         "flag_values": np.arange(4, dtype=np.int8), "flag_meanings": FLAG_MEANINGS}),
        },
        coords={"frame": ("frame", np.arange(len(idx)), {"units": "1", "long_name": "tracked frame, 0-based"}),
                "node": ("node", np.arange(options.nodes),
                         {"units": "1", "long_name": "centreline point, 0 at the root"}),
                "axis": ("axis", ["x", "z"],
                         {"units": "1", "long_name": "axis: x from the root along the feather, z up"}),
                "frame_time": ("frame", np.array(times), {"units": "s", "long_name": "video time less start_at"})},
        attrs={"video": str(path), "root_u_px": u0, "root_v_px": v0, "direction": options.direction,
                   "scale_px_per_m": float(scale.px_per_m), "scale_method": scale.method,
                   "start_at_s": float(options.start_at), "frames_lost": lost},
    )


def summary(ds: xr.Dataset) -> dict:
    """Numbers of a feather track: tip deflection and angle ranges, mean length, frames lost."""
    ok = ds["quality"].values == OK
    d = ds["tip_deflection"].values[ok]
    a = np.degrees(ds["tip_angle"].values[ok])
    t = ds["frame_time"].values
    return {"tip_deflection_min_m": float(d.min()), "tip_deflection_max_m": float(d.max()),
            "tip_angle_min_deg": float(a.min()), "tip_angle_max_deg": float(a.max()),
            "mean_length_m": float(np.nanmean(ds["length"].values)), "duration_s": float(t[-1] - t[0]),
            "frames": len(t), "frames_lost": int((~ok).sum())}


def plot_feather(ds: xr.Dataset, path: Path) -> Path:
    """Tip deflection [mm] over time, and every tenth centreline in the root frame."""
    from featherstar.figures import pyplot, save_figure

    plt = pyplot()

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    a.plot(ds["frame_time"].values, 1e3 * ds["tip_deflection"].values)
    a.set_xlabel("time [s]")
    a.set_ylabel("tip deflection [mm]")
    a.grid(alpha=0.3)
    shape = ds["shape"].values
    for k in range(0, len(shape), max(1, len(shape) // 10)):
        b.plot(1e3 * shape[k, :, 0], 1e3 * shape[k, :, 1], ".-", lw=1, ms=3)
    b.set_xlabel("x from root [mm]")
    b.set_ylabel("z [mm]")
    b.set_aspect("equal", adjustable="datalim")
    b.grid(alpha=0.3)
    return save_figure(fig, path, dpi=100, format="png")
