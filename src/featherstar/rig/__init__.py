"""The thrust rig: one feather flapped by a servo above a load cell (HX711), measured from the PC.

``measure(device, stroke, cycles, repeats)`` runs repeats of a stroke on a rig board (or the
``sim://?rig=1`` twin) and returns the mean thrust per cycle and per repeat as a Dataset;
``plot_measurement`` draws one, ``plot_comparison`` several side by side, like the source's
Figure 5 (measured thrust per controller, mean and spread). The load-cell calibration's
example value is featherstar.device.hx711.DEFAULT_COUNTS_PER_NEWTON.
"""

from typing import TYPE_CHECKING

from featherstar.lazy import lazy_package

if TYPE_CHECKING:
    from featherstar.rig.measure import measure, summary
    from featherstar.rig.figures import plot_comparison, plot_measurement

lazy_package(__name__, {
    "featherstar.rig.measure": ("measure", "summary"),
    "featherstar.rig.figures": ("plot_comparison", "plot_measurement"),
})

__all__ = ["measure", "plot_comparison", "plot_measurement", "summary"]
