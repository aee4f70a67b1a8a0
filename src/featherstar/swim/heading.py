"""Heading from the direction of travel, and the vertical turn reported apart from it.

The robot's own yaw is undefined while its thrust axis is near vertical (and the azimuth of the
axis jumps by up to 180 deg there), so the heading of a run is taken from where it goes, not
where it points:

- **heading** psi(t) = atan2(v_y, v_x), the azimuth of the path's tangent in the top view,
  unwrapped, over the frames where the horizontal speed is meaningful:
  ``|v_h| >= MIN_HORIZONTAL_SPEED_M_S`` and ``|v_h| >= MIN_HORIZONTAL_FRACTION * |v|`` (the
  direction of travel at least ~5.7 deg from the vertical). Over a gap of frames where it is not
  (the robot moving vertically), the heading may have turned by any amount unseen; we take the
  smallest angle between the directions either side of the gap (in (-180, 180] deg) and count the
  gaps. With fewer than two such frames the heading change is undefined: ``None`` with a reason,
  never a number.
- **climb angle** gamma(t) = atan2(v_z, |v_h|), the elevation of the direction of travel
  (+90 deg straight up), defined wherever |v| >= MIN_HORIZONTAL_SPEED_M_S. The **vertical turn**
  is its change between the first and the last such frame; the **total turn** is the angle swept
  by the 3-D direction of travel (sum of the angles between successive tangents), which also
  counts loops in a vertical plane that leave the climb angle where it was.

Inputs are world velocities (n, 3) [m/s] (the simulator's ``velocity_world``; for positions, use
:func:`velocity_from_positions`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

#: Horizontal speed below which the direction of travel in the top view is noise [m/s]
#: (1 mm/s: a tenth of the slowest speeds the source reports, 5-20 mm/s).
MIN_HORIZONTAL_SPEED_M_S = 1e-3
#: Horizontal speed below this fraction of the 3-D speed counts as vertical travel (0.1: the
#: direction of travel within ~5.7 deg of the vertical).
MIN_HORIZONTAL_FRACTION = 0.1


@dataclasses.dataclass(frozen=True)
class TravelTurns:
    """Turns of the direction of travel over a run.

    Attributes:
        heading: (n,) heading [rad], unwrapped, NaN where the horizontal speed is not meaningful.
        climb: (n,) climb angle [rad], NaN where the speed is below MIN_HORIZONTAL_SPEED_M_S.
        heading_change_deg: heading change over the run [deg] or None (undefined: see reason).
        heading_undefined_reason: why the heading change is None, else None.
        heading_defined_fraction: fraction of frames where the heading is defined.
        heading_gaps: runs of frames without a heading between frames with one (bridged by the
            smallest angle).
        vertical_turn_deg: climb angle at the last frame less at the first [deg] or None.
        total_turn_deg: angle swept by the 3-D direction of travel [deg].
    """

    heading: np.ndarray
    climb: np.ndarray
    heading_change_deg: float | None
    heading_undefined_reason: str | None
    heading_defined_fraction: float
    heading_gaps: int
    vertical_turn_deg: float | None
    total_turn_deg: float

    def as_dict(self) -> dict:
        """The JSON numbers (no arrays)."""
        return {"heading_change_deg": self.heading_change_deg,
                "heading_undefined_reason": self.heading_undefined_reason,
                "heading_defined_fraction": self.heading_defined_fraction, "heading_gaps": self.heading_gaps,
                "vertical_turn_deg": self.vertical_turn_deg, "total_turn_deg": self.total_turn_deg}


def velocity_from_positions(t: np.ndarray, position: np.ndarray) -> np.ndarray:
    """(n, 3) velocity [m/s] from times (n,) [s] and positions (n, 3) [m] (second-order differences)."""
    t = np.asarray(t, dtype=float)
    p = np.asarray(position, dtype=float)
    if len(t) < 2:
        return np.zeros_like(p)
    return np.gradient(p, t, axis=0)


def _wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


def travel_turns(velocity_world: np.ndarray, min_speed: float = MIN_HORIZONTAL_SPEED_M_S,
                 min_fraction: float = MIN_HORIZONTAL_FRACTION) -> TravelTurns:
    """Heading, climb angle and their changes for world velocities (n, 3) [m/s] (module docstring)."""
    v = np.asarray(velocity_world, dtype=float)
    if v.ndim != 2 or v.shape[1] != 3:
        raise ValueError(f"velocities must have shape (n, 3), got {v.shape}")
    n = len(v)
    vh = np.hypot(v[:, 0], v[:, 1])
    speed = np.linalg.norm(v, axis=1)
    ok_h = (vh >= min_speed) & (vh >= min_fraction * speed)
    ok_3 = speed >= min_speed
    heading = np.full(n, np.nan)
    gaps = 0
    idx = np.flatnonzero(ok_h)
    if idx.size:
        raw = np.arctan2(v[idx, 1], v[idx, 0])
        # unwrap within runs of consecutive frames; across a gap take the smallest angle
        steps = np.array([_wrap(d) for d in np.diff(raw)])
        gaps = int(np.count_nonzero(np.diff(idx) > 1))
        heading[idx] = raw[0] + np.concatenate([[0.0], np.cumsum(steps)])
    climb = np.where(ok_3, np.arctan2(v[:, 2], vh), np.nan)
    if idx.size >= 2:
        change, reason = float(np.degrees(heading[idx[-1]] - heading[idx[0]])), None
    else:
        change = None
        reason = ("no frame moves horizontally" if idx.size == 0 else "only one frame moves horizontally") + (
            f" (horizontal speed >= {min_speed * 1e3:g} mm/s and >= {min_fraction:g} x the speed): "
            "the direction of travel is vertical or the robot is still")
    k3 = np.flatnonzero(ok_3)
    vertical = float(np.degrees(climb[k3[-1]] - climb[k3[0]])) if k3.size >= 2 else None
    total = 0.0
    if k3.size >= 2:
        u = v[k3] / speed[k3, None]
        # atan2(|a x b|, a.b): accurate for small angles, where arccos(a.b) loses half the digits
        cross = np.linalg.norm(np.cross(u[1:], u[:-1]), axis=1)
        total = float(np.degrees(np.sum(np.arctan2(cross, np.einsum("ni,ni->n", u[1:], u[:-1])))))
    return TravelTurns(heading=heading, climb=climb, heading_change_deg=change, heading_undefined_reason=reason,
                       heading_defined_fraction=float(idx.size / n) if n else 0.0, heading_gaps=gaps,
                       vertical_turn_deg=vertical, total_turn_deg=total)
