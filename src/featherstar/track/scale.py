"""From pixels to metres in the tank plane: a plain scale, a ruler, or a checkerboard homography.

World frame of a plain scale or ruler: origin at the bottom-left corner of the frame, x to the
right, y up (image rows grow downward), so headings turn counter-clockwise as seen on screen.
Pixel coordinates (u, v) are OpenCV's: the centre of the top-left pixel is (0, 0).
With a calibration the plane is the board's (origin at its first inner corner), after removing
lens distortion.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from featherstar.errors import require_positive


@dataclasses.dataclass(frozen=True)
class PlaneScale:
    """How pixels map to the tank plane. ``px_per_m`` [px/m] for a uniform scale; when
    ``homography`` (3, 3) is set it maps undistorted pixels to metres on the plane instead, and
    ``camera_matrix`` (3, 3) / ``distortion`` (k,) undistort first. ``method`` says where it came from;
    a calibration also states the ``image_size`` (W, H) [px] it holds for, its fit's ``residual_px``
    and its ``source`` (file and frame)."""

    px_per_m: float
    method: str = "scale"
    homography: tuple | None = None
    camera_matrix: tuple | None = None
    distortion: tuple | None = None
    image_size: tuple[int, int] | None = None
    residual_px: float | None = None
    source: str | None = None

    def check_frame(self, width: int, height: int, what: str) -> None:
        """ValueError when a calibration for another frame size is used on a ``width`` x ``height`` ``what``."""
        if self.image_size is not None and tuple(self.image_size) != (width, height):
            raise ValueError(f"the calibration ({self.source or self.method}) is for "
                             f"{self.image_size[0]} x {self.image_size[1]} px frames; {what} is {width} x {height}")

    def attrs(self) -> dict:
        """The scale as netCDF attributes (a calibration's matrices flattened)."""
        out: dict = {"scale_px_per_m": float(self.px_per_m), "scale_method": self.method}
        if self.homography is not None:
            out["plane_homography"] = np.asarray(self.homography, float).ravel()
        if self.camera_matrix is not None:
            out["camera_matrix"] = np.asarray(self.camera_matrix, float).ravel()
            out["distortion"] = np.asarray(self.distortion, float)
        if self.residual_px is not None:
            out["calibration_rms_px"] = float(self.residual_px)
        if self.source is not None:
            out["calibration_source"] = self.source
        return out

    def to_world(self, u: np.ndarray, v: np.ndarray, height: int) -> tuple[np.ndarray, np.ndarray]:
        """(x, y) [m] of pixel positions u, v (n,) [px] in a frame ``height`` px tall."""
        u = np.asarray(u, float)
        v = np.asarray(v, float)
        if self.homography is None:
            return (u + 0.5) / self.px_per_m, (height - 0.5 - v) / self.px_per_m
        pts = np.stack([u, v], axis=-1).reshape(-1, 1, 2)
        if self.camera_matrix is not None:
            from featherstar.track import require

            cv2 = require("cv2")
            ok = np.isfinite(pts).all(axis=-1).ravel()
            und = np.full_like(pts, np.nan)
            if ok.any():
                k = np.array(self.camera_matrix)
                crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-10)  # the default stops at 5
                und[ok] = cv2.undistortPoints(pts[ok], k, np.array(self.distortion), None, None, k, crit)
            pts = und
        h = np.array(self.homography)
        p = np.concatenate([pts.reshape(-1, 2), np.ones((pts.shape[0], 1))], axis=1) @ h.T
        xy = p[:, :2] / p[:, 2:]
        return xy[:, 0].reshape(u.shape), xy[:, 1].reshape(u.shape)

    def heading_to_world(self, u, v, angle_px, height: int) -> np.ndarray:
        """World heading [rad] of directions ``angle_px`` (n,) [rad] measured in the image
        (atan2(dv, du), rows down) at pixels u, v (n,): maps a short step along each direction."""
        u = np.asarray(u, float)
        v = np.asarray(v, float)
        a = np.asarray(angle_px, float)
        x0, y0 = self.to_world(u, v, height)
        x1, y1 = self.to_world(u + 10 * np.cos(a), v + 10 * np.sin(a), height)
        return np.arctan2(y1 - y0, x1 - x0)


def from_scale(px_per_m) -> PlaneScale:
    """A uniform scale of ``px_per_m`` [px/m] (finite, > 0)."""
    return PlaneScale(require_positive("--scale", px_per_m, "px/m"), "scale")


def parse_ruler(text: str) -> PlaneScale:
    """``X1,Y1,X2,Y2,METRES``: two pixels and the distance between them on the plane."""
    from featherstar.cli_types import numbers
    from featherstar.design.quantities import RANGES

    x1, y1, x2, y2, metres = numbers(text, "--ruler", 5, "X1,Y1,X2,Y2,METRES")
    where = f"--ruler {text!r}"
    for v in (x1, y1, x2, y2):
        RANGES["pixel"].check(v, where)
    RANGES["ruler_m"].check(metres, where)
    try:
        scale = from_ruler(x1, y1, x2, y2, metres)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    RANGES["px_per_m"].check(scale.px_per_m, f"{where} gives a scale of {scale.px_per_m:g} px/m")
    return scale


def from_ruler(x1: float, y1: float, x2: float, y2: float, metres: float) -> PlaneScale:
    """A uniform scale from pixels (x1, y1), (x2, y2) [px] that are ``metres`` [m] apart."""
    metres = require_positive("ruler length", metres, "m")
    px = math.hypot(x2 - x1, y2 - y1)
    if not px > 0:
        raise ValueError(f"ruler end points must differ, got ({x1}, {y1}) and ({x2}, {y2}) (zero length)")
    return PlaneScale(px / metres, "ruler")
