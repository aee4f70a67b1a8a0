"""Association across frames: one robot, one candidate (or none) per frame, each frame flagged.

No position is ever invented: a frame without an accepted candidate is NaN with its reason.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from featherstar.errors import require_positive

#: Per-frame quality flags (CF-style ``flag_values`` / ``flag_meanings`` in the Dataset).
OK, LOST, JUMP, EDGE = 0, 1, 2, 3
FLAG_MEANINGS = "ok lost jump edge"


@dataclasses.dataclass
class Linked:
    """One track: u, v, angle_px, size_px (n,) [px, rad], NaN where ``quality`` (n,) int8 is not OK;
    ``marker_id`` the marker followed (-1 for a blob)."""

    u: np.ndarray
    v: np.ndarray
    angle_px: np.ndarray
    size_px: np.ndarray
    quality: np.ndarray
    marker_id: int


def link(candidates: list[np.ndarray], max_step_px: float, marker_id: int | None = None) -> Linked:
    """Follow one object through ``candidates`` (a CANDIDATE array per frame).

    marker_id: the marker to follow; None follows the first id seen (blobs have -1).
    max_step_px: the farthest [px] the object may move per frame; a nearest candidate farther than
    ``max_step_px`` times the frames since the last accepted one is a JUMP (a bubble, another
    object), not the robot. The first accepted candidate is the largest one in its frame.
    A candidate cut by the frame's edge is flagged EDGE and not used (its centre is biased).
    """
    max_step_px = require_positive("max step", max_step_px, "px per frame")
    n = len(candidates)
    out = Linked(u=np.full(n, np.nan), v=np.full(n, np.nan), angle_px=np.full(n, np.nan), size_px=np.full(n, np.nan),
                 quality=np.full(n, LOST, np.int8), marker_id=-1)
    last = None
    last_frame = 0
    for i, c in enumerate(candidates):
        if marker_id is not None:
            c = c[c["marker_id"] == marker_id]
        if not len(c):
            continue
        if last is None:
            pick = c[np.argmax(c["size_px"])]
        else:
            d = np.hypot(c["u"] - last[0], c["v"] - last[1])
            pick = c[np.argmin(d)]
            if d.min() > max_step_px * (i - last_frame):
                out.quality[i] = JUMP
                continue
        if marker_id is None:
            marker_id = int(pick["marker_id"])
        if pick["edge"]:
            out.quality[i] = EDGE
            continue
        out.u[i], out.v[i], out.angle_px[i], out.size_px[i] = pick["u"], pick["v"], pick["angle_px"], pick["size_px"]
        out.quality[i] = OK
        last, last_frame = (pick["u"], pick["v"]), i
    out.marker_id = -1 if marker_id is None else marker_id
    return out
