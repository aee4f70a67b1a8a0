"""Reading a video: its frames and the time stamp of each, from the container (not frame / fps)."""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from featherstar.errors import require_nonnegative
from featherstar.track import require

log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class VideoInfo:
    """What a video file holds: ``width``, ``height`` [px], nominal ``fps`` [1/s] and
    ``frame_count`` as the container states them (the count may be an estimate)."""

    path: str
    width: int
    height: int
    fps: float
    frame_count: int


def _open(path: str | Path):
    cv2 = require("cv2")
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"video {str(p)!r} does not exist")
    cap = cv2.VideoCapture(str(p))
    if not cap.isOpened():
        cap.release()
        raise ValueError(f"video {str(p)!r} is not a video that OpenCV/FFmpeg can read")
    return cap


def probe(path: str | Path) -> tuple[VideoInfo, np.ndarray]:
    """Open ``path``, check it has at least one frame; return its VideoInfo and first frame
    (H, W, 3) BGR uint8. ValueError naming the file when it is not a video or has no frames."""
    cv2 = require("cv2")
    cap = _open(path)
    try:
        ok, frame = cap.read()
        if not ok or frame is None:
            raise ValueError(f"video {str(path)!r} has no frames")
        info = VideoInfo(str(path), int(frame.shape[1]), int(frame.shape[0]),
                         float(cap.get(cv2.CAP_PROP_FPS) or 0.0), int(cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0))
    finally:
        cap.release()
    return info, frame


def frames(path: str | Path, start_at: float = 0.0, step: int = 1) -> Iterator[tuple[int, float, np.ndarray]]:
    """Yield (frame index, time [s], frame (H, W, 3) BGR uint8) for every ``step``-th frame.

    The time is the frame's presentation time stamp from the container less ``start_at`` [s];
    frames stamped before ``start_at`` are skipped (decoded, not returned). Frames skipped by
    ``step`` are grabbed without being converted.
    """
    cv2 = require("cv2")
    start_at = require_nonnegative("--start-at", start_at, "s")
    cap = _open(path)
    try:
        index = -1
        while True:
            index += 1
            if not cap.grab():
                return
            stamp = cap.get(cv2.CAP_PROP_POS_MSEC) / 1e3
            if stamp + 1e-9 < start_at or index % step:
                continue
            ok, frame = cap.retrieve()
            if not ok:
                log.warning("frame %d of %s could not be decoded; skipped", index, path)
                continue
            yield index, stamp - start_at, frame
    finally:
        cap.release()
