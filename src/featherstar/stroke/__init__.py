"""The flapping stroke: the root-angle profile commanded to a feather, and the servo between.

A stroke rises 0 -> A in ``rise``, holds at A for ``hold``, falls A -> 0 in ``fall`` and holds at
0 for ``hold``: period = rise + fall + 2 hold (SPEC part A). An angle > 0 turns the feather's tip
down, so the rise is the power stroke. Ramps are ``"cosine"`` (half-cosine, the default: the
angular velocity is continuous, as a real servo's must be) or ``"linear"``.
"""

from typing import TYPE_CHECKING

from featherstar.lazy import lazy_package

if TYPE_CHECKING:
    from featherstar.stroke.profile import Stroke, stroke_angle, stroke_angle_rate
    from featherstar.stroke.servo import ServoModel
    from featherstar.stroke.shapes import SHAPES

lazy_package(__name__, {
    "featherstar.stroke.profile": ("Stroke", "stroke_angle", "stroke_angle_rate"),
    "featherstar.stroke.servo": ("ServoModel",),
    "featherstar.stroke.shapes": ("SHAPES",),
})

__all__ = ["SHAPES", "Stroke", "ServoModel", "stroke_angle", "stroke_angle_rate"]
