"""The robot swimming: 6-DOF rigid-body simulation with feather thrust and detachment events."""

from typing import TYPE_CHECKING

from featherstar.lazy import lazy_package

if TYPE_CHECKING:
    from featherstar.swim.events import Event, load_events, parse_detach, parse_layer_switch
    from featherstar.swim.simulate import SwimOptions, summary, swim
    from featherstar.swim.trajectory import heading

lazy_package(__name__, {
    "featherstar.swim.events": ("Event", "load_events", "parse_detach", "parse_layer_switch"),
    "featherstar.swim.simulate": ("SwimOptions", "summary", "swim"),
    "featherstar.swim.trajectory": ("heading",),
})

__all__ = ["Event", "load_events", "parse_detach", "parse_layer_switch", "SwimOptions", "heading", "summary", "swim"]
