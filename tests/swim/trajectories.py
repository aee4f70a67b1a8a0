"""Closed-form test trajectories (positions and velocities), independent of the simulator.

Each returns (t (n,) [s], position (n, 3) [m], velocity (n, 3) [m/s]) from analytic formulae,
with optional seeded measurement-like noise on the positions.
"""

from __future__ import annotations

import numpy as np


def straight(speed=0.02, heading_deg=30.0, duration=10.0, n=201):
    t = np.linspace(0.0, duration, n)
    d = np.array([np.cos(np.radians(heading_deg)), np.sin(np.radians(heading_deg)), 0.0])
    return t, speed * t[:, None] * d, np.tile(speed * d, (n, 1))


def helix(radius=0.1, turns=1.5, climb_speed=0.0, duration=20.0, n=801):
    """Anticlockwise (seen from above) circle of ``radius`` m, ``turns`` turns, rising at climb_speed m/s."""
    t = np.linspace(0.0, duration, n)
    w = 2 * np.pi * turns / duration
    pos = np.stack([radius * np.cos(w * t), radius * np.sin(w * t), climb_speed * t], axis=1)
    vel = np.stack([-radius * w * np.sin(w * t), radius * w * np.cos(w * t), np.full(n, climb_speed)], axis=1)
    return t, pos, vel


def vertical_climb(speed=0.02, duration=10.0, n=201, jitter_m_s=2e-4, seed=3):
    """Straight up, with a seeded horizontal velocity jitter (a real run is never exactly vertical)."""
    t = np.linspace(0.0, duration, n)
    rng = np.random.default_rng(seed)
    vel = np.zeros((n, 3))
    vel[:, 2] = speed
    vel[:, :2] = rng.normal(0.0, jitter_m_s, (n, 2))
    pos = np.concatenate([[np.zeros(3)], np.cumsum(0.5 * (vel[1:] + vel[:-1]) * np.diff(t)[:, None], axis=0)])
    return t, pos, vel


def loop_then_straight(radius=0.1, duration=10.0, n=401):
    """A full loop in the vertical x-z plane: climb angle back where it started, 360 deg swept in 3-D."""
    t = np.linspace(0.0, duration, n)
    w = 2 * np.pi / duration
    pos = np.stack([radius * np.sin(w * t), np.zeros(n), radius * (1 - np.cos(w * t))], axis=1)
    vel = np.stack([radius * w * np.cos(w * t), np.zeros(n), radius * w * np.sin(w * t)], axis=1)
    return t, pos, vel
