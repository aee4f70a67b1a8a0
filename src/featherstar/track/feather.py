"""Track a feather from a side view: segment, skeletonise, order from the root, resample.

``track_feather(path, scale, root_px)`` returns, per frame, the centreline at ``nodes`` points
evenly spaced in arc length from the root, (frame, node, axis) [m] in the feather's root frame
(x along the rest direction, z up), with the tip angle and tip deflection -- the layout of the
``shape`` that ``featherstar feather thrust --out`` writes, so the two overlay directly.

Per frame: dark pixels (Otsu threshold) -> the connected part nearest the root -> scikit-image
skeleton -> the longest skeleton path from the pixel nearest the root -> extended at the tip
along its tangent to the end of the segmented feather less half its width (a skeleton stops
short of a rounded end) -> smoothed and resampled to arc length. A frame whose nearest dark
object lies more than ``max_root_gap_px`` from the root is flagged lost (its centreline would
begin with a jump from the root to something else).

``check_plausible`` then asks whether the video is one feather clamped on the rig at all (a CLI
fuzz found a swim video, the robot seen from above, "tracked" as a 94 mm feather with no frame
lost): the root must stay fixed (the tracked object at --root in most frames), the shape must be a
chain from the root (its skeleton one path, not a star of six feathers round a body), its length
must stay the same (a feather does not stretch) and, where the design is given, agree with the
design's feather length. ``featherstar track feather`` refuses a video that fails (exit 2).
"""

from __future__ import annotations

import dataclasses
import logging
import math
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


#: A frame's tracked object may lie this far from --root [px] and still be the clamped feather: the
#: root is a clicked pixel at the clamp's edge (a click misses by a few px, more on a large frame),
#: where the feather's end is anti-aliased (1-2 px). Farther, the nearest dark object is something
#: else, or has moved; its centreline would begin with that jump.
MAX_ROOT_GAP_PX = 10.0
#: ``check_plausible``'s limits. Measured on the synthetic rig video (tests/track, 40 x 120 mm,
#: 2000 px/m, +-35 deg tip angle) against a synthetic swim (render_swim, 640 px/m, root on the
#: robot's first position): root gap 0 px in every frame against up to 14 px (over 10 px in 23 of
#: 60 frames, flagged lost); branching 0 against a median 0.63 (a body and six feathers); length
#: 119.7-120.9 mm (5th-95th percentile) against 56-251 mm.
#: Most frames must have the object at the root: more than this fraction away is no clamped feather.
MAX_DETACHED_FRACTION = 0.2
#: A chain's skeleton: skeletonize leaves spurs of a few pixels at a thick, blunt end (under 5 % of
#: a feather 100 px long); a loop from glare or a frayed edge adds some more.
MAX_BRANCHING = 0.2
#: A feather does not stretch: (95th - 5th percentile) / median of its length over the frames.
#: Motion blur or glare that loses a tip now and then stays well within it.
MAX_LENGTH_SPREAD = 0.25
#: The tracked length against the design's feather length (relative): the scale (a ruler's few %),
#: a root hidden behind the clamp (a few mm) and the skeleton's ends (half the width) stay within it;
#: a wrong --scale or the body's centre-to-tip length of a swim video does not.
LENGTH_TOLERANCE = 0.2


@dataclasses.dataclass(frozen=True)
class FeatherTrackOptions:
    """nodes: points along the centreline (>= 3); direction: +1 if the feather points to the
    right of its root in the image at rest, -1 to the left; start_at: video time that becomes 0 [s];
    min_length_px: a centreline shorter than this [px] counts as not found; max_root_gap_px: a
    frame whose nearest dark object is farther than this from the root [px] counts as not found."""

    nodes: int = 12
    direction: int = 1
    start_at: float = 0.0
    min_length_px: float = 20.0
    max_root_gap_px: float = MAX_ROOT_GAP_PX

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


@dataclasses.dataclass(frozen=True)
class Trace:
    """One frame's centreline and what says whether it is a feather at the root.

    Attributes:
        line: (m, 2) ordered points (u, v) [px], the root first, the tip extended to the mask's end.
        root_gap_px: distance from the root to the nearest pixel of the mask [px] (0 when the root
            lies on it).
        branching: the fraction of the skeleton's pixels off the root-to-tip path (0 for a chain;
            about 5/6 for a body with six feathers seen from above).
    """

    line: np.ndarray
    root_gap_px: float
    branching: float


def centreline_px(mask: np.ndarray, root_px: tuple[float, float]) -> np.ndarray | None:
    """(m, 2) ordered points (u, v) [px] from the root to the tip of ``mask``'s skeleton, with
    the root point first and the tip extended to the end of the mask; None if no path."""
    trace = trace_centreline(mask, root_px)
    return trace.line if trace is not None else None


def trace_centreline(mask: np.ndarray, root_px: tuple[float, float]) -> Trace | None:
    """``centreline_px``'s line with the root gap and the skeleton's branching (``Trace``); None if
    no path."""
    cv2 = require("cv2")
    morphology = require("skimage.morphology")
    skel = morphology.skeletonize(mask)
    ys, xs = np.nonzero(skel)
    if len(xs) < 2:
        return None
    my, mx = np.nonzero(mask)
    root_gap = float(np.sqrt(np.min((mx - root_px[0]) ** 2 + (my - root_px[1]) ** 2)))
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
    return Trace(np.vstack([np.asarray(root_px, float), pts]), root_gap, 1.0 - len(path) / len(xs))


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
    times, idx, shapes, quality, lengths, gaps, branching = [], [], [], [], [], [], []
    for i, t, frame in frames(path, options.start_at):
        gray = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
        mask = segment(gray, (u0, v0))
        trace = trace_centreline(mask, (u0, v0)) if mask is not None else None
        shape = np.full((options.nodes, 2), np.nan)
        length = np.nan
        q = LOST
        gaps.append(trace.root_gap_px if trace is not None else np.nan)
        branching.append(trace.branching if trace is not None else np.nan)
        if trace is not None and trace.root_gap_px <= options.max_root_gap_px:
            pts, length_px = resample(trace.line, options.nodes)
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
        seen = np.array(gaps)[np.isfinite(gaps)]
        near = (f" (the nearest dark object was {seen.min():.0f}-{seen.max():.0f} px from it, more than "
                f"{options.max_root_gap_px:g} px)" if seen.size else "")
        raise ValueError(f"no feather was found next to --root {u0:g},{v0:g} in any of the {len(idx)} frames{near}")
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
            "root_gap": ("frame", np.array(gaps) / scale.px_per_m,
                         {"units": "m", "long_name": "distance from the root to the nearest dark object"}),
            "branching": ("frame", np.array(branching),
                          {"units": "1", "long_name": "fraction of the skeleton off the root-to-tip path"}),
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
                   "start_at_s": float(options.start_at), "frames_lost": lost,
                   "max_root_gap_px": float(options.max_root_gap_px)},
    )


def plausibility(ds: xr.Dataset, design_length_m: float | None = None) -> dict:
    """What ``check_plausible`` measures of a feather track: frames with an object at all
    (``seen``), of them how many lie off the root (``detached``, beyond the track's
    max_root_gap_px) and how far (``root_gap_px``: min, max of those), the median ``branching``, the
    length's median and 5th-95th percentiles [m] (frames tracked), and the design's length [m] or None."""
    px_per_m = float(ds.attrs["scale_px_per_m"])
    gap = ds["root_gap"].values * px_per_m
    seen = np.isfinite(gap)
    off = seen & (gap > float(ds.attrs.get("max_root_gap_px", MAX_ROOT_GAP_PX)))
    length = ds["length"].values[ds["quality"].values == OK]
    length = length[np.isfinite(length)]
    pct = np.percentile(length, [5, 50, 95]) if length.size else np.full(3, np.nan)
    br = ds["branching"].values[seen]
    return {"seen": int(seen.sum()), "detached": int(off.sum()),
            "root_gap_px": [float(gap[off].min()), float(gap[off].max())] if off.any() else None,
            "branching": float(np.median(br)) if br.size else None,
            "length_m": float(pct[1]), "length_p5_m": float(pct[0]), "length_p95_m": float(pct[2]),
            "design_length_m": design_length_m}


def check_plausible(ds: xr.Dataset, design_length_m: float | None = None) -> dict:
    """``plausibility(ds, design_length_m)`` when the track looks like one feather clamped at its
    root (see the module docstring); else ValueError naming each measurement against what a rig
    feather gives, and pointing a swim video to ``featherstar track swim``."""
    m = plausibility(ds, design_length_m)
    px_per_m = float(ds.attrs["scale_px_per_m"])
    problems = []
    if m["seen"] and m["detached"] > MAX_DETACHED_FRACTION * m["seen"]:
        lo, hi = m["root_gap_px"]
        problems.append(f"the root does not stay fixed: in {m['detached']} of {m['seen']} frames the nearest dark "
                        f"object lies {lo:.1f}-{hi:.1f} px ({1e3 * lo / px_per_m:.0f}-{1e3 * hi / px_per_m:.0f} mm) "
                        f"from --root, where a feather clamped on the rig stays within "
                        f"{ds.attrs.get('max_root_gap_px', MAX_ROOT_GAP_PX):g} px of it")
    if m["branching"] is not None and m["branching"] > MAX_BRANCHING:
        problems.append(f"the shape is not a chain from the root: a median {100 * m['branching']:.0f} % of its "
                        f"skeleton branches off the root-to-tip path (a feather's: under {100 * MAX_BRANCHING:.0f} %)")
    length = m["length_m"]
    if math.isfinite(length) and (m["length_p95_m"] - m["length_p5_m"]) > MAX_LENGTH_SPREAD * length:
        problems.append(f"its length changes from {1e3 * m['length_p5_m']:.0f} to {1e3 * m['length_p95_m']:.0f} mm "
                        f"(5th-95th percentile over the frames; a feather's stays within "
                        f"{100 * MAX_LENGTH_SPREAD:.0f} % of its {1e3 * length:.0f} mm)")
    if design_length_m is not None and math.isfinite(length) and \
            abs(length - design_length_m) > LENGTH_TOLERANCE * design_length_m:
        problems.append(f"the tracked 'feather' is {1e3 * length:.0f} mm long, the design's feather is "
                        f"{1e3 * design_length_m:.0f} mm (more than {100 * LENGTH_TOLERANCE:.0f} % apart; is "
                        f"--scale/--ruler right?)")
    if problems:
        raise ValueError("this does not look like a side view of one feather on the rig: " + "; ".join(problems)
                         + ". A swim video (the robot seen from above)? use `featherstar track swim`")
    return m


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
