"""Smoothing for speed: a Savitzky-Golay filter on each unbroken run of tracked frames.

Runs shorter than the window get no speed (NaN): the filter never bridges a lost frame.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from featherstar.errors import require_int_at_least


@dataclasses.dataclass
class Velocity:
    """vx, vy, speed (n,) [m/s]; NaN where not estimated. ``window`` frames, ``polyorder``."""

    vx: np.ndarray
    vy: np.ndarray
    speed: np.ndarray
    window: int
    polyorder: int


def window_frames(window_s: float, frame_interval_s: float, polyorder: int = 2) -> int:
    """The odd number of frames nearest ``window_s`` [s], at least polyorder + 2 (rounded up to odd)."""
    w = round(window_s / frame_interval_s) | 1
    return max(w, (polyorder + 2) | 1)


def runs(valid: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) index pairs of the unbroken runs of True in ``valid`` (n,) bool."""
    v = np.concatenate([[False], np.asarray(valid, bool), [False]])
    edges = np.flatnonzero(np.diff(v.astype(np.int8)))
    return list(zip(edges[::2], edges[1::2]))


def savgol_velocity(x: np.ndarray, y: np.ndarray, frame_interval_s: float, window: int,
                    polyorder: int = 2) -> Velocity:
    """Velocity of positions x, y (n,) [m] sampled every ``frame_interval_s`` [s]: the first
    derivative of a least-squares polynomial of ``polyorder`` over ``window`` (odd) frames,
    applied to each run of finite samples at least ``window`` long (scipy.signal.savgol_filter,
    mode 'interp' at the ends of a run)."""
    from scipy.signal import savgol_filter

    window = require_int_at_least("Savitzky-Golay window", window, polyorder + 2)
    if window % 2 == 0:
        raise ValueError(f"Savitzky-Golay window must be odd, got {window}")
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    vx = np.full(x.shape, np.nan)
    vy = np.full(x.shape, np.nan)
    for a, b in runs(np.isfinite(x) & np.isfinite(y)):
        if b - a < window:
            continue
        vx[a:b] = savgol_filter(x[a:b], window, polyorder, deriv=1, delta=frame_interval_s)
        vy[a:b] = savgol_filter(y[a:b], window, polyorder, deriv=1, delta=frame_interval_s)
    return Velocity(vx, vy, np.hypot(vx, vy), window, polyorder)
