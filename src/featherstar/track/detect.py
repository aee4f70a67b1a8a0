"""Per-frame detection: candidate robot positions in one image, nothing across frames.

Each detector returns a structured array of candidates (:data:`CANDIDATE`): pixel centre u, v
[px], direction ``angle_px`` [rad] of the marker's x axis in the image (atan2(dv, du), rows
down; NaN for a blob), ``size_px`` (marker side or blob equivalent diameter [px]), the marker
id (-1 for a blob) and whether it touches the frame's edge (a cut blob's centroid is biased).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from featherstar.errors import require_positive
from featherstar.track import require
from featherstar.track.choices import DICTIONARIES

CANDIDATE = np.dtype([("u", "f8"), ("v", "f8"), ("angle_px", "f8"), ("size_px", "f8"),
                      ("marker_id", "i4"), ("edge", "?")])


def aruco_detector(dictionary: str = "4x4_50"):
    """An OpenCV ArucoDetector for ``dictionary`` (one of :data:`DICTIONARIES`) with sub-pixel
    corner refinement."""
    if dictionary not in DICTIONARIES:
        raise ValueError(f"marker dictionary must be one of {', '.join(DICTIONARIES)}, got {dictionary!r}")
    cv2 = require("cv2")
    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, "DICT_" + dictionary.upper()))
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    params.cornerRefinementWinSize = 3
    return cv2.aruco.ArucoDetector(d, params)


def detect_aruco(gray: np.ndarray, detector) -> np.ndarray:
    """Markers in ``gray`` (H, W) uint8: centre = mean of the four refined corners; angle_px is
    the direction from the midpoint of the left edge to that of the right edge."""
    corners, ids, _ = detector.detectMarkers(gray)
    out = np.zeros(0 if ids is None else len(ids), CANDIDATE)
    h, w = gray.shape
    for i, (c, mid) in enumerate(zip(corners, [] if ids is None else ids.ravel())):
        c = c.reshape(4, 2).astype(float)
        centre = c.mean(axis=0)
        right = 0.5 * (c[1] + c[2]) - 0.5 * (c[0] + c[3])
        side = 0.25 * sum(np.hypot(*(c[(k + 1) % 4] - c[k])) for k in range(4))
        edge = bool((c.min(axis=0) < 1).any() or c[:, 0].max() > w - 2 or c[:, 1].max() > h - 2)
        out[i] = (centre[0], centre[1], np.arctan2(right[1], right[0]), side, int(mid), edge)
    return out


@dataclasses.dataclass(frozen=True)
class BlobParams:
    """Dark-blob detection against a background image.

    threshold: grey levels [0-255] a pixel must be darker than the background to count.
    min_width_px: structures thinner than this (feathers, bubble rims, noise) are opened away [px].
    min_area_px: smallest blob kept [px^2]."""

    threshold: float = 30.0
    min_width_px: int = 9
    min_area_px: float = 200.0

    def __post_init__(self) -> None:
        require_positive("blob threshold", self.threshold, "grey levels")
        require_positive("blob min_width_px", self.min_width_px, "px")
        require_positive("blob min_area_px", self.min_area_px, "px^2")


def background(gray_frames: list[np.ndarray], percentile: float = 90.0) -> np.ndarray:
    """(H, W) float32 background from frames spread over the video: a high percentile per pixel,
    so a dark robot that moves away from a pixel in more than (100 - percentile) % of the frames
    is removed, while brief bright bubbles and sensor noise are not taken as the background."""
    if not gray_frames:
        raise ValueError("background needs at least one frame, got none")
    return np.percentile(np.stack(gray_frames), percentile, axis=0).astype(np.float32)


def detect_blob(gray: np.ndarray, bg: np.ndarray, params: BlobParams = BlobParams()) -> np.ndarray:
    """Dark blobs in ``gray`` (H, W) uint8 against ``bg`` (H, W): pixels darker than the
    background by ``params.threshold``, opened with a disc of ``min_width_px`` (removes feathers),
    outer contours filled (a light marker on the body leaves no hole); centre = area centroid."""
    cv2 = require("cv2")
    diff = bg - gray.astype(np.float32)
    mask = (diff > params.threshold).astype(np.uint8)
    k = int(params.min_width_px) | 1
    mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)))
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    h, w = gray.shape
    found = []
    for c in contours:
        m = cv2.moments(c)
        if m["m00"] < params.min_area_px:
            continue
        x, y, bw, bh = cv2.boundingRect(c)
        edge = x <= 0 or y <= 0 or x + bw >= w or y + bh >= h
        found.append((m["m10"] / m["m00"], m["m01"] / m["m00"], np.nan, 2 * np.sqrt(m["m00"] / np.pi), -1, edge))
    return np.array(found, CANDIDATE)
