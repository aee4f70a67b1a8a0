"""``--calibration``: a checkerboard lying on the tank plane gives the lens distortion and the plane.

One view of the board (an image, or the first frame of a video where it is found) and a fixed
simple camera model: a pinhole with the principal point at the frame's centre, square pixels,
a nominal focal length ``max(W, H)`` and one radial term k1 (OpenCV's model, x_d = x (1 + k1 r^2)
in normalised coordinates). With the plane's homography free, the nominal focal length loses no
generality: only k1 / f^2 shapes the distortion in pixels, and the homography takes whatever
perspective the true focal length and the board's tilt give. k1 and the 8 homography entries are
fitted together to the board's corners (cv2.findChessboardCornersSB, sub-pixel) by least squares.

The plane's frame: origin at the board's outer inner corner nearest the image's bottom-left, x
along the board edge from it that runs most to the right, y along the other (up the image), so
headings turn counter-clockwise on screen as with a plain scale.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import re
from pathlib import Path

import numpy as np

from featherstar.track import require
from featherstar.track.scale import PlaneScale

log = logging.getLogger(__name__)

#: Frames of a calibration video looked at for the board (spread over its first ones).
MAX_VIDEO_FRAMES = 60


@dataclasses.dataclass(frozen=True)
class Board:
    """A checkerboard: ``cols`` x ``rows`` inner corners, squares of ``square_m`` [m]."""

    cols: int
    rows: int
    square_m: float

    def __post_init__(self) -> None:
        if self.cols < 3 or self.rows < 3:
            raise ValueError(f"--board needs at least 3 x 3 inner corners, got {self.cols}x{self.rows}")
        if not (math.isfinite(self.square_m) and self.square_m > 0):
            raise ValueError(f"--board square size must be a finite number > 0 m, got {self.square_m!r}")


def parse_board(text: str | None) -> Board:
    """``COLSxROWS,SQUARE_M``: inner corners across and down, and the square's side [m]."""
    if text is None:
        raise ValueError("--calibration needs --board COLSxROWS,SQUARE_M (inner corners and square side in m)")
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*,\s*([^,\s]+)\s*", text)
    if not m:
        raise ValueError(f"--board must be COLSxROWS,SQUARE_M (e.g. 9x6,0.025), got {text!r}")
    try:
        square = float(m.group(3))
    except ValueError:
        raise ValueError(f"--board square size must be a number in m, got {m.group(3)!r}") from None
    return Board(int(m.group(1)), int(m.group(2)), square)


def _grey_views(path: str | Path):
    """Yield (frame index, grey image) of ``path``: one for an image, up to MAX_VIDEO_FRAMES for a video."""
    cv2 = require("cv2")
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"calibration {str(p)!r} does not exist")
    img = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
    if img is not None:
        yield 0, img
        return
    from featherstar.track.video import frames, probe

    try:
        info, _ = probe(p)
    except ValueError:
        raise ValueError(f"calibration {str(p)!r} is neither an image nor a video OpenCV can read") from None
    step = max(1, info.frame_count // MAX_VIDEO_FRAMES) if info.frame_count > MAX_VIDEO_FRAMES else 1
    for count, (i, _t, frame) in enumerate(frames(p, 0.0, step)):
        if count >= MAX_VIDEO_FRAMES:
            return
        yield i, cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)


def find_board(path: str | Path, board: Board) -> tuple[np.ndarray, tuple[int, int], int]:
    """The board's inner corners (rows, cols, 2) [px] as found (OpenCV's order), the image size
    (W, H) [px] and the frame index. ValueError naming the file when no view shows the board."""
    cv2 = require("cv2")
    flags = cv2.CALIB_CB_EXHAUSTIVE | cv2.CALIB_CB_ACCURACY
    looked = 0
    for i, grey in _grey_views(path):
        looked += 1
        ok, corners = cv2.findChessboardCornersSB(grey, (board.cols, board.rows), flags=flags)
        if ok and corners is not None and len(corners) == board.cols * board.rows:
            return corners.reshape(board.rows, board.cols, 2).astype(float), (grey.shape[1], grey.shape[0]), i
    what = "image" if looked == 1 else f"{looked} frames"
    raise ValueError(f"no {board.cols}x{board.rows} checkerboard found in calibration {str(path)!r} "
                     f"(looked at {what}); check --board (inner corners, not squares)")


def orient(corners: np.ndarray) -> np.ndarray:
    """``corners`` (rows, cols, 2) reordered so [0, 0] is the outer corner nearest the image's
    bottom-left (least u - v) and the first row runs from it along the edge most to the right."""
    variants = [a for g in (corners, corners.transpose(1, 0, 2)) for a in (g, g[::-1], g[:, ::-1], g[::-1, ::-1])]

    def score(a: np.ndarray) -> float:
        return a[0, 0, 0] - a[0, 0, 1]

    best = min(score(a) for a in variants)
    at_origin = [a for a in variants if score(a) <= best + 1e-9]

    def rightward(a):
        d = a[0, -1] - a[0, 0]
        return d[0] / max(np.hypot(*d), 1e-12)

    return max(at_origin, key=rightward)


def _project(params: np.ndarray, obj: np.ndarray, centre: np.ndarray, focal: float) -> np.ndarray:
    k1 = params[0]
    g = np.append(params[1:], 1.0).reshape(3, 3)
    p = np.column_stack([obj, np.ones(len(obj))]) @ g.T
    u = p[:, :2] / p[:, 2:]
    x = (u - centre) / focal
    return centre + (u - centre) * (1 + k1 * np.sum(x * x, axis=1))[:, None]


def fit_plane(corners: np.ndarray, board: Board, size: tuple[int, int]) -> tuple[PlaneScale, dict]:
    """Fit k1 and the plane's homography to ``corners`` (rows, cols, 2) [px] of ``board`` in an
    image of ``size`` (W, H); returns the PlaneScale and the fit's numbers."""
    cv2 = require("cv2")
    from scipy.optimize import least_squares

    g = orient(corners)
    rows, cols = g.shape[:2]
    jj, ii = np.mgrid[0:rows, 0:cols]
    obj = np.stack([ii.ravel(), jj.ravel()], axis=1) * board.square_m
    img = g.reshape(-1, 2)
    width, height = size
    centre = np.array([(width - 1) / 2, (height - 1) / 2])
    focal = float(max(width, height))
    g0, _ = cv2.findHomography(obj, img)
    if g0 is None:
        raise ValueError("the checkerboard's corners give no homography (degenerate board view)")
    g0 = g0 / g0[2, 2]
    x0 = np.concatenate([[0.0], g0.ravel()[:8]])
    res = least_squares(lambda p: (_project(p, obj, centre, focal) - img).ravel(), x0, method="lm")
    k1 = float(res.x[0])
    gm = np.append(res.x[1:], 1.0).reshape(3, 3)
    h = np.linalg.inv(gm)
    h = h / h[2, 2]
    resid = (_project(res.x, obj, centre, focal) - img).reshape(-1, 2)
    rms = float(np.sqrt(np.mean(np.sum(resid ** 2, axis=1))))
    spacing = np.concatenate([np.hypot(*np.diff(g, axis=0).reshape(-1, 2).T),
                              np.hypot(*np.diff(g, axis=1).reshape(-1, 2).T)])
    px_per_m = float(np.median(spacing) / board.square_m)
    camera = ((focal, 0.0, float(centre[0])), (0.0, focal, float(centre[1])), (0.0, 0.0, 1.0))
    scale = PlaneScale(px_per_m, "calibration", homography=tuple(map(tuple, h.tolist())), camera_matrix=camera,
                       distortion=(k1, 0.0, 0.0, 0.0, 0.0), image_size=(int(width), int(height)),
                       residual_px=rms)
    info = {"board": f"{board.cols}x{board.rows}", "square_m": board.square_m, "k1": k1, "focal_px": focal,
            "reprojection_rms_px": rms, "px_per_m": px_per_m, "image_size": [int(width), int(height)]}
    if rms > 1.0:
        log.warning("checkerboard fit leaves %.2f px RMS: the lens may need more than one radial term", rms)
    return scale, info


def from_calibration(path: str | Path, board: Board | str | None) -> PlaneScale:
    """The PlaneScale (undistortion + plane homography) from a checkerboard image or video ``path``.
    ValueError naming the file when it cannot be read or shows no board."""
    if not isinstance(board, Board):
        board = parse_board(board)
    corners, size, frame = find_board(path, board)
    scale, info = fit_plane(corners, board, size)
    log.info("calibration %s (frame %d): k1 %.4f, %.1f px/m, reprojection RMS %.3f px", path, frame, info["k1"],
             info["px_per_m"], info["reprojection_rms_px"])
    return dataclasses.replace(scale, source=f"{path} (frame {frame})")
