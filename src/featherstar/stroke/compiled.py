"""Compiled stroke profile: the root angle, rate and acceleration the numba kernels evaluate.

Split from ``featherstar.stroke.profile`` (the Stroke parameters) so that building a Stroke, as
every command-line parser and the device driver do, does not import the compiler. Shape codes
are ``featherstar.stroke.shapes.SHAPES``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from featherstar.integrate.fastmath import FASTMATH


@numba.njit(cache=True, fastmath=FASTMATH)
def _ramp(x: float, shape: int) -> tuple[float, float, float]:
    """Normalised ramp 0 -> 1 for x in [0, 1]: value and its first and second x-derivatives."""
    if shape == 0:
        c = math.cos(math.pi * x)
        return 0.5 - 0.5 * c, 0.5 * math.pi * math.sin(math.pi * x), 0.5 * math.pi**2 * c
    return x, 1.0, 0.0


@numba.njit(cache=True, fastmath=FASTMATH)
def segment_angle_rate_acc(seg: int, tloc: float, rise: float, fall: float, amplitude: float,
                           shape: int) -> tuple[float, float, float]:
    """Angle [rad], rate [rad/s], acceleration [rad/s^2] at time tloc [s] into segment ``seg``
    (0 rise, 1 hold at the amplitude, 2 fall, 3 hold at 0); the segment's own formula holds on its
    closed interval, so a time step inside one segment never sees the next one's acceleration.

    A linear ramp's acceleration is 0 between its corners (the corners' impulses are not returned).
    """
    if seg == 0:
        v, d, dd = _ramp(tloc / rise, shape)
        return amplitude * v, amplitude * d / rise, amplitude * dd / rise**2
    if seg == 1:
        return amplitude, 0.0, 0.0
    if seg == 2:
        v, d, dd = _ramp(tloc / fall, shape)
        return amplitude * (1.0 - v), -amplitude * d / fall, -amplitude * dd / fall**2
    return 0.0, 0.0, 0.0


@numba.njit(cache=True, fastmath=FASTMATH)
def stroke_segment(t: float, rise: float, fall: float, hold: float) -> tuple[int, float]:
    """(segment, time into it [s]) of time t [s] in the periodic stroke."""
    period = rise + fall + 2.0 * hold
    tau = t - period * math.floor(t / period)
    if tau < rise:
        return 0, tau
    tau -= rise
    if tau < hold:
        return 1, tau
    tau -= hold
    if tau < fall:
        return 2, tau
    return 3, tau - fall


@numba.njit(cache=True, fastmath=FASTMATH)
def angle_rate_acc_scalar(t: float, rise: float, fall: float, hold: float, amplitude: float,
                          shape: int) -> tuple[float, float, float]:
    """Commanded root angle [rad], rate [rad/s] and acceleration [rad/s^2] at time t [s] (periodic)."""
    seg, tloc = stroke_segment(t, rise, fall, hold)
    return segment_angle_rate_acc(seg, tloc, rise, fall, amplitude, shape)


@numba.njit(cache=True, fastmath=FASTMATH)
def angle_rate_scalar(t: float, rise: float, fall: float, hold: float, amplitude: float,
                      shape: int) -> tuple[float, float]:
    """Commanded root angle [rad] and its rate [rad/s] at time t [s] (any t, periodic)."""
    a, r, _ = angle_rate_acc_scalar(t, rise, fall, hold, amplitude, shape)
    return a, r


@numba.njit(cache=True, fastmath=FASTMATH)
def _angle_rate_array(t: np.ndarray, rise: float, fall: float, hold: float, amplitude: float,
                      shape: int) -> tuple[np.ndarray, np.ndarray]:
    angle = np.empty(t.shape[0])
    rate = np.empty(t.shape[0])
    for i in range(t.shape[0]):
        angle[i], rate[i] = angle_rate_scalar(t[i], rise, fall, hold, amplitude, shape)
    return angle, rate
