"""Synthetic videos with known truth, for the tracker's tests and the report's accuracy check.

Not the tracker: this module shares no code with detect/link/smooth/scale (its pixel convention
is stated here independently), so a test of the tracker against it is not a test of the tracker
against itself. ``render_swim`` draws a top view of the robot -- a dark body disc with six feathers and an ArUco
marker -- moving along a given trajectory over a textured, unevenly lit tank floor, with sensor
noise, motion blur (three sub-exposures), a few drifting bubbles, optional occlusion, and H.264
compression through imageio-ffmpeg; optionally radial lens distortion (:class:`Lens`, barrel
for k1 < 0). ``render_board`` draws a checkerboard on the tank plane (for ``--calibration``),
``render_feather`` a side view of one feather. The robot is drawn 4x supersampled and averaged down, so its
position is sub-pixel exact. Convention (the same as the tracker's plain scale, stated here
independently): pixel centres at integers, u = x s - 0.5, v = H - 0.5 - y s, heading counter-
clockwise from +x. Every random draw comes from one seeded generator.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from featherstar.track import require

SUPERSAMPLE = 4


@dataclasses.dataclass(frozen=True)
class Lens:
    """Radial lens distortion drawn into a frame, OpenCV's model: a point at normalised undistorted
    coordinates (x, y) appears at (x, y) (1 + k1 r^2), r^2 = x^2 + y^2, through a pinhole of focal
    length ``focal_px`` [px] with the principal point at the frame's centre ((W - 1)/2, (H - 1)/2).
    k1 < 0 is barrel distortion (straight lines bow outward)."""

    k1: float = -0.15
    focal_px: float = 1000.0

    def camera(self, width: int, height: int):
        """(camera matrix (3, 3), distortion (5,)) in OpenCV's layout."""
        k = np.array([[self.focal_px, 0, (width - 1) / 2], [0, self.focal_px, (height - 1) / 2], [0, 0, 1.0]])
        return k, np.array([self.k1, 0.0, 0.0, 0.0, 0.0])

    def distort(self, u, v, width: int, height: int):
        """Where undistorted pixels u, v (n,) [px] appear in the distorted frame."""
        cx, cy, f = (width - 1) / 2, (height - 1) / 2, self.focal_px
        x, y = (np.asarray(u, float) - cx) / f, (np.asarray(v, float) - cy) / f
        g = 1 + self.k1 * (x * x + y * y)
        return cx + f * x * g, cy + f * y * g

    def maps(self, width: int, height: int):
        """cv2.remap maps (H, W) float32: for each distorted output pixel, the undistorted pixel to
        sample (the model inverted iteratively to 1e-6 px)."""
        cv2 = require("cv2")
        k, d = self.camera(width, height)
        vv, uu = np.mgrid[0:height, 0:width].astype(np.float64)
        pts = np.stack([uu.ravel(), vv.ravel()], axis=1).reshape(-1, 1, 2)
        crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-9)
        und = cv2.undistortPoints(pts, k, d, None, None, k, crit).reshape(height, width, 2)
        return und[..., 0].astype(np.float32), und[..., 1].astype(np.float32)


def _writer(path, width: int, height: int, fps: float, crf: int):
    imageio_ffmpeg = require("imageio_ffmpeg")
    w = imageio_ffmpeg.write_frames(str(path), (width, height), fps=fps, codec="libx264", pix_fmt_in="bgr24",
                                    macro_block_size=1, ffmpeg_log_level="error",
                                    output_params=["-preset", "veryfast", "-crf", str(crf)])
    w.send(None)
    return w


@dataclasses.dataclass
class SwimTruth:
    """What was drawn: times t (n,) [s], x, y (n,) [m], heading (n,) [rad], speed (n,) [m/s],
    visible (n,) bool (the whole robot in the frame and not occluded), px_per_m, size."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    speed: np.ndarray
    visible: np.ndarray
    px_per_m: float
    width: int
    height: int
    lens: Lens | None = None


def arc_path(duration: float, fps: float, start=(0.3, 0.3), heading0_deg=10.0, speed=0.06,
             pulse=0.3, stroke_hz=1.0, turn_deg_s=20.0, sub=20):
    """An arc swum with a pulsing speed s(t) = speed (1 + pulse sin(2 pi stroke_hz t)) [m/s] and a
    constant turn rate; returns times (n,) [s], x, y [m], heading [rad], speed [m/s] at frames of
    ``fps``, positions integrated by the trapezoid rule on a grid ``sub`` times finer."""
    n = round(duration * fps)
    tf = np.arange(n * sub + 1) / (fps * sub)
    s = speed * (1 + pulse * np.sin(2 * np.pi * stroke_hz * tf))
    h = np.radians(heading0_deg + turn_deg_s * tf)
    vx, vy = s * np.cos(h), s * np.sin(h)
    dt = np.diff(tf)
    x = start[0] + np.concatenate([[0], np.cumsum(0.5 * (vx[1:] + vx[:-1]) * dt)])
    y = start[1] + np.concatenate([[0], np.cumsum(0.5 * (vy[1:] + vy[:-1]) * dt)])
    k = np.arange(n) * sub
    return tf[k], x[k], y[k], h[k], s[k]


def _background(rng, width, height, colour=(150.0, 165.0, 175.0)):
    cv2 = require("cv2")
    coarse = rng.normal(0, 1, (height // 16 + 2, width // 16 + 2)).astype(np.float32)
    blotch = cv2.resize(coarse, (width, height), interpolation=cv2.INTER_CUBIC)
    grain = cv2.GaussianBlur(rng.normal(0, 1, (height, width)).astype(np.float32), (0, 0), 1.2)
    yy, xx = np.mgrid[0:height, 0:width].astype(np.float32)
    r2 = ((xx - 0.35 * width) / width) ** 2 + ((yy - 0.4 * height) / height) ** 2
    light = 1.1 - 0.7 * r2  # uneven lighting: bright off-centre spot, darker corners
    tex = 1 + 0.06 * blotch + 0.05 * grain
    return (np.array(colour, np.float32)[None, None, :] * (tex * light)[..., None]).astype(np.float32)


def _marker(marker_id: int, dictionary: str = "DICT_4X4_50", module_px=16):
    cv2 = require("cv2")
    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary))
    m = cv2.aruco.generateImageMarker(d, marker_id, 6 * module_px)  # 4x4 bits + black border
    m = cv2.copyMakeBorder(m, module_px, module_px, module_px, module_px, cv2.BORDER_CONSTANT, value=255)
    return m.astype(np.float32), 8  # image and its side in modules (white quiet zone included)


def _draw_robot(canvas, mask, cu, cv, heading, s, body_r, feather_l, phase, marker_img):
    """Draw into fine ``canvas`` (grey, float) / ``mask`` (coverage) with the centre at fine (cu, cv)."""
    cv2 = require("cv2")
    k = SUPERSAMPLE
    shift = 4
    f = 1 << shift
    c = (round(cu * f), round(cv * f))
    rb = body_r * s * k
    for j in range(6):  # feathers: projected length flaps with the stroke
        a = heading + np.pi / 6 + j * np.pi / 3
        length = rb + feather_l * s * k * (0.8 + 0.2 * np.cos(phase))
        tip = (round((cu + length * np.cos(a)) * f), round((cv - length * np.sin(a)) * f))
        cv2.line(canvas, c, tip, 45.0, int(0.008 * s * k), cv2.LINE_8, shift)
        cv2.line(mask, c, tip, 1.0, int(0.008 * s * k), cv2.LINE_8, shift)
    cv2.circle(canvas, c, round(rb * f), 60.0, -1, cv2.LINE_8, shift)
    cv2.circle(mask, c, round(rb * f), 1.0, -1, cv2.LINE_8, shift)
    if marker_img is not None:
        img, _modules = marker_img
        side = img.shape[0]
        a = 2 * rb * 0.8 / np.sqrt(2) / side  # marker (with quiet zone) inside the body disc
        rot = np.array([[np.cos(heading), np.sin(heading)], [-np.sin(heading), np.cos(heading)]])  # rows down
        m = a * rot
        r = int(a * side * 0.75) + 3  # the rotated marker's half diagonal, in fine pixels
        x0, y0 = int(cu) - r, int(cv) - r
        off = np.array([cu - x0, cv - y0]) - m @ np.full(2, (side - 1) / 2)
        aff = np.hstack([m, off[:, None]])
        warped = cv2.warpAffine(img, aff, (2 * r, 2 * r), flags=cv2.INTER_LINEAR, borderValue=0)
        cover = cv2.warpAffine(np.ones_like(img), aff, (2 * r, 2 * r), flags=cv2.INTER_LINEAR, borderValue=0)
        sub = canvas[y0:y0 + 2 * r, x0:x0 + 2 * r]
        sub[:] = sub * (1 - cover) + warped * cover


def render_swim(path, t, x, y, heading, speed, *, fps, width=1280, height=720, px_per_m=1280.0, seed=0,
                marker=True, marker_id=3, occlude=None, body_r=0.04, feather_l=0.05, noise=3.0,
                bubbles=4, crf=20, lens: Lens | None = None) -> SwimTruth:
    """Write ``path`` (.mp4, H.264) of the robot at x, y (n,) [m] with heading (n,) [rad] at times
    t (n,) [s]; ``occlude`` = (t0, t1) [s] covers the robot with a bright plate then; ``lens``
    distorts each frame (before noise and compression). Returns the truth (undistorted, in metres)."""
    cv2 = require("cv2")
    maps = lens.maps(width, height) if lens is not None else None
    rng = np.random.default_rng(seed)
    bg = _background(rng, width, height)
    bg16 = np.round(bg).astype(np.int16)
    pad = 32  # sensor noise: a bank of fields, each frame a seeded pick and offset (fast to draw)
    bank = np.round(rng.normal(0, noise, (6, height + pad, width + pad))).astype(np.int16)
    marker_img = _marker(marker_id) if marker else None
    k = SUPERSAMPLE
    half = int((body_r + feather_l) * px_per_m) + 6
    bub = [{"u": rng.uniform(0, width), "v": rng.uniform(0, height), "r": rng.uniform(3, 7), "vu": rng.uniform(-20, 20),
                "vv": rng.uniform(-60, -20)} for _ in range(bubbles)]
    dt = 1.0 / fps
    visible = np.zeros(len(t), bool)
    w = _writer(path, width, height, fps, crf)
    for i, ti in enumerate(t):
        frame = bg16.copy()
        u = x[i] * px_per_m - 0.5
        v = height - 0.5 - y[i] * px_per_m
        u0, v0 = int(np.floor(u)) - half, int(np.floor(v)) - half
        size = 2 * half + 1
        acc = np.zeros((size * k, size * k), np.float32)
        cov = np.zeros_like(acc)
        _draw_robot(acc, cov, (u - u0 + 0.5) * k - 0.5, (v - v0 + 0.5) * k - 0.5, heading[i], px_per_m,
                    body_r, feather_l, 2 * np.pi * ti, marker_img)
        acc *= cov  # grey premultiplied by coverage (the marker lies inside the body)
        grey0 = cv2.resize(acc, (size, size), interpolation=cv2.INTER_AREA)
        alpha0 = cv2.resize(cov, (size, size), interpolation=cv2.INTER_AREA)
        # motion blur: an exposure of half a frame as three sub-images along the velocity
        # (symmetric about the frame time, so the truth is the centre)
        grey = np.zeros_like(grey0)
        alpha = np.zeros_like(alpha0)
        for f_ in (-0.25, 0.0, 0.25):
            du_ = f_ * dt * speed[i] * np.cos(heading[i]) * px_per_m
            dv_ = -f_ * dt * speed[i] * np.sin(heading[i]) * px_per_m
            tr = np.array([[1, 0, du_], [0, 1, dv_]], np.float64)
            grey += cv2.warpAffine(grey0, tr, (size, size), flags=cv2.INTER_LINEAR) / 3
            alpha += cv2.warpAffine(alpha0, tr, (size, size), flags=cv2.INTER_LINEAR) / 3
        a0, a1 = max(u0, 0), min(u0 + size, width)
        b0, b1 = max(v0, 0), min(v0 + size, height)
        if a1 > a0 and b1 > b0:
            sl = (slice(b0 - v0, b1 - v0), slice(a0 - u0, a1 - u0))
            al = alpha[sl][..., None]
            tint = np.array([1.0, 0.95, 0.9], np.float32)  # a brownish robot
            frame[b0:b1, a0:a1] = np.round(bg[b0:b1, a0:a1] * (1 - al) + grey[sl][..., None] * tint)
        inside = u0 >= 0 and v0 >= 0 and u0 + size <= width and v0 + size <= height
        occluded = occlude is not None and occlude[0] <= ti <= occlude[1]
        if occluded:
            cv2.rectangle(frame, (u0 - 10, v0 - 10), (u0 + size + 10, v0 + size + 10), (235, 235, 235), -1)
        visible[i] = inside and not occluded
        for b in bub:  # bright bubbles with a darker rim, drifting
            bu, bv = b["u"] + b["vu"] * ti, (b["v"] + b["vv"] * ti) % height
            cv2.circle(frame, (int(bu * 16), int(bv * 16)), int(b["r"] * 16), (110, 110, 110), 2, cv2.LINE_AA, 4)
            cv2.circle(frame, (int(bu * 16), int(bv * 16)), int(b["r"] * 10), (245, 245, 245), -1, cv2.LINE_AA, 4)
        if maps is not None:
            frame = np.round(cv2.remap(frame.astype(np.float32), *maps, cv2.INTER_LINEAR,
                                       borderMode=cv2.BORDER_REPLICATE)).astype(np.int16)
        j, du, dv = rng.integers(len(bank)), rng.integers(pad), rng.integers(pad)
        frame += bank[j, dv:dv + height, du:du + width, None]
        np.clip(frame, 0, 255, out=frame)
        w.send(frame.astype(np.uint8))
    w.close()
    return SwimTruth(np.asarray(t), np.asarray(x), np.asarray(y), np.asarray(heading), np.asarray(speed),
                     visible, px_per_m, width, height, lens)


def feather_shapes(t, length=0.12, nodes=200, tip_angle_amp_deg=35.0, hz=1.0):
    """Centrelines (n, nodes, 2) [m] (x, z in the root frame, z up) of a feather bending like a
    tip-loaded cantilever, body angle theta(s) = a(t) (2 s/L - (s/L)^2), a(t) = amp sin(2 pi hz t),
    integrated along the arc length s (trapezoid rule)."""
    s = np.linspace(0, length, nodes)
    a = np.radians(tip_angle_amp_deg) * np.sin(2 * np.pi * hz * np.asarray(t))
    theta = a[:, None] * (2 * s / length - (s / length) ** 2)[None, :]
    ds_ = np.diff(s)
    cx, cz = np.cos(theta), np.sin(theta)
    x = np.concatenate([np.zeros((len(a), 1)), np.cumsum(0.5 * (cx[:, 1:] + cx[:, :-1]) * ds_, axis=1)], axis=1)
    z = np.concatenate([np.zeros((len(a), 1)), np.cumsum(0.5 * (cz[:, 1:] + cz[:, :-1]) * ds_, axis=1)], axis=1)
    return np.stack([x, z], axis=-1)


def render_feather(path, t, shapes, *, fps, root_px=(120.0, 180.0), width=640, height=360, px_per_m=2000.0,
                   thickness_px=5, seed=0, noise=3.0, crf=20):
    """Write ``path`` (.mp4, H.264): a side view of a dark feather (centrelines (n, m, 2) [m],
    root frame, x right, z up) on a light, unevenly lit background with noise. The feather is drawn
    anti-aliased at 1/16 px; its round end caps reach half the thickness beyond the tip."""
    cv2 = require("cv2")
    rng = np.random.default_rng(seed)
    bg = _background(rng, width, height, colour=(215.0, 215.0, 210.0))
    w = _writer(path, width, height, fps, crf)
    for shape in shapes:
        frame = bg.copy()
        u = root_px[0] + shape[:, 0] * px_per_m
        v = root_px[1] - shape[:, 1] * px_per_m
        pts = np.round(np.stack([u, v], axis=1) * 16).astype(np.int32)
        cv2.polylines(frame, [pts], False, (40.0, 40.0, 45.0), thickness_px, cv2.LINE_AA, 4)
        cv2.rectangle(frame, (int(root_px[0]) - 40, int(root_px[1]) - 12), (int(root_px[0]) - 4, int(root_px[1]) + 12),
                      (40.0, 40.0, 45.0), -1)  # the rig's clamp, beside the root
        frame += rng.normal(0, noise, (height, width, 1)).astype(np.float32)
        w.send(np.clip(frame, 0, 255).astype(np.uint8))
    w.close()


def board_corners(cols: int, rows: int, square_m: float, origin_m=(0.1, 0.05)):
    """(rows, cols, 2) tank positions [m] of a checkerboard's inner corners: corner (j, i) at
    origin + (i, j) square_m, the first row along +x at the bottom (origin: the bottom-left one)."""
    i, j = np.meshgrid(np.arange(cols), np.arange(rows))
    return np.stack([origin_m[0] + i * square_m, origin_m[1] + j * square_m], axis=-1)


def render_board(path, cols: int, rows: int, square_m: float, origin_m=(0.1, 0.05), *, width=1280, height=720,
                 px_per_m=1280.0, lens: Lens | None = None, seed=0, noise=3.0, frames: int = 1, fps: float = 30.0,
                 crf: int = 18) -> np.ndarray:
    """Write a checkerboard lying on the tank plane with ``cols`` x ``rows`` inner corners of
    ``square_m`` [m] squares (see :func:`board_corners`), on the textured floor, with a white
    margin of half a square, 4x supersampled, optionally distorted by ``lens``: a still image
    (``path`` .png) or ``frames`` frames of video (.mp4). Returns the inner corners' undistorted
    pixels (rows, cols, 2) [px] (u = x s - 0.5, v = H - 0.5 - y s)."""
    cv2 = require("cv2")
    rng = np.random.default_rng(seed)
    k = SUPERSAMPLE
    fine = np.zeros((height * k, width * k), np.float32)
    cover = np.zeros_like(fine)

    def poly(xy_m, value, target):
        u = (xy_m[:, 0] * px_per_m - 0.5 + 0.5) * k - 0.5   # fine-pixel centres of the u = x s - 0.5 rule
        v = (height - 0.5 - xy_m[:, 1] * px_per_m + 0.5) * k - 0.5
        pts = np.round(np.stack([u, v], axis=1) * 16).astype(np.int32)
        cv2.fillPoly(target, [pts], value, cv2.LINE_8, 4)

    x0, y0 = origin_m[0] - square_m, origin_m[1] - square_m  # the outer squares' corner
    m = square_m / 2

    def rect(a: float, b: float, c: float, d: float) -> np.ndarray:
        return np.array([[a, b], [c, b], [c, d], [a, d]], float)

    poly(rect(x0 - m, y0 - m, x0 + (cols + 1) * square_m + m, y0 + (rows + 1) * square_m + m), 1.0, cover)
    for jj in range(rows + 1):
        for ii in range(cols + 1):
            if (ii + jj) % 2 == 0:
                xa, ya = x0 + ii * square_m, y0 + jj * square_m
                poly(rect(xa, ya, xa + square_m, ya + square_m), 1.0, fine)
    grey = cv2.resize(np.where(fine > 0, 30.0, 235.0).astype(np.float32) * cover, (width, height),
                      interpolation=cv2.INTER_AREA)
    alpha = cv2.resize(cover, (width, height), interpolation=cv2.INTER_AREA)
    bg = _background(rng, width, height)
    light = bg.mean(axis=2) / bg.mean()
    img = bg * (1 - alpha[..., None]) + (grey * light)[..., None] * np.ones(3, np.float32)
    if lens is not None:
        img = cv2.remap(img.astype(np.float32), *lens.maps(width, height), cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_REPLICATE)
    shots = [np.clip(img + rng.normal(0, noise, (height, width, 1)), 0, 255).astype(np.uint8)
             for _ in range(frames)]
    if Path(path).suffix.lower() == ".mp4":
        w = _writer(path, width, height, fps, crf)
        for s in shots:
            w.send(s)
        w.close()
    elif not cv2.imwrite(str(path), shots[0]):
        raise ValueError(f"cannot write image {str(path)!r}")
    c = board_corners(cols, rows, square_m, origin_m)
    return np.stack([c[..., 0] * px_per_m - 0.5, height - 0.5 - c[..., 1] * px_per_m], axis=-1)
