"""A hobby-servo model between the commanded stroke and the feather's root angle.

The servo is a position controller whose output speed is limited by its motor's linear
torque-speed curve: with a load torque tau opposing the motion, the fastest it can turn is
``no_load_speed * (1 - tau / stall_torque)`` (zero at stall; an aiding load does not speed it
up). Inside that limit it closes the position error with a first-order response of
``bandwidth``. This is what keeps the source's controller 1 (0.1 s rise, no hold) from reaching
the commanded 40 deg.

Defaults are those of the MG996R class of metal-gear servo at 4.8 V, typical of such robots:
0.17 s per 60 deg with no load (6.16 rad/s) and 9.4 kg cm (0.92 N m) stall torque, from the
manufacturer's data sheet (TowerPro MG996R).
"""

from __future__ import annotations

import dataclasses
import math

from featherstar.errors import require_positive


@dataclasses.dataclass(frozen=True)
class ServoModel:
    """Servo limits.

    Attributes:
        no_load_speed: top speed with no load [rad/s].
        stall_torque: torque at which the speed falls to zero [N m].
        bandwidth: position-loop bandwidth inside the limits [1/s].
    """

    no_load_speed: float = math.radians(60.0) / 0.17
    stall_torque: float = 9.4 * 9.80665e-2
    bandwidth: float = 60.0

    def __post_init__(self) -> None:
        require_positive("servo no-load speed", self.no_load_speed, "rad/s")
        require_positive("servo stall torque", self.stall_torque, "N m")
        require_positive("servo bandwidth", self.bandwidth, "1/s")
