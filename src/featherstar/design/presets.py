"""Named designs of the source, defined once (SI units)."""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass(frozen=True)
class FeatherDesign:
    """A feather's planform and its stroke's timing, the source's design vector p.

    Attributes:
        width: feather width w [m].
        length: feather length l [m].
        rise: stroke rise time t_rise [s].
        fall: stroke fall time t_fall [s].
        hold: hold time after each ramp t_hold [s].
    """

    width: float
    length: float
    rise: float
    fall: float
    hold: float


#: The source's experimentally best design p* = [40 mm, 120 mm, 0.1 s, 0.5 s, 0 s]
#: ("controller 1" on the 40 x 120 mm feather; SPEC part A, the design study).
P_STAR = FeatherDesign(width=0.040, length=0.120, rise=0.1, fall=0.5, hold=0.0)
