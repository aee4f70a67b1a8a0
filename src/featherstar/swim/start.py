"""Where and how a swim starts: the start attitudes, the tank's bounds and the robot's radius."""

from __future__ import annotations

import math

import numpy as np

from featherstar.robot.configuration import Configuration

STARTS = {"horizontal": (math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0),   # body z -> world +x
          "down": (0.0, 1.0, 0.0, 0.0),                                             # body z -> world -z
          "up": (1.0, 0.0, 0.0, 0.0)}


def robot_radius(config: Configuration) -> float:
    """Radius of a sphere round the robot [m]: largest slot radius plus its feather length."""
    return max(s.radius + layer.feather_length for layer in config.robot.layers for s in layer.slots)


def tank_bounds(opts, radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lowest, highest position of the body origin (3,) [m], start position (3,) [m]) in the
    tank of ``opts`` for a robot of ``radius`` [m] (unbounded without a tank); ValueError when
    the tank is too small."""
    if opts.tank is None:
        return np.full(3, -np.inf), np.full(3, np.inf), np.zeros(3)
    lx, ly, lz = opts.tank
    if 2 * radius >= min(lx, ly) or 2 * radius >= lz:
        raise ValueError(f"tank {list(opts.tank)} m is too small for a robot of radius {radius:.3f} m")
    lo, hi = np.array([-lx / 2, -ly / 2, -lz]), np.array([lx / 2, ly / 2, 0.0])
    return lo, hi, np.array([0.0, 0.0, -radius - 1e-3 if opts.mode == "rod" else -lz / 2])


def tilted(q, tilt_deg: float) -> tuple[float, ...]:
    """Quaternion ``q`` [w, x, y, z] (body -> world) turned by ``tilt_deg`` about the world y axis."""
    h = math.radians(tilt_deg) / 2
    a0, a2 = math.cos(h), math.sin(h)                    # rotation about world y: [cos, 0, sin, 0]
    w, x, y, z = q
    return (a0 * w - a2 * y, a0 * x + a2 * z, a0 * y + a2 * w, a0 * z - a2 * x)
