"""The optimiser's defaults that ``featherstar optimize --help`` shows, in a module that imports
nothing heavy (issue 14); ``space`` and ``cmaes`` import them from here.

The bounds are the source's design-study ranges (``featherstar.optimize.space`` says why each).
"""

from __future__ import annotations

from featherstar.constants import MAX_STROKE_AMPLITUDE_DEG

#: Parameters the optimiser may vary and their default bounds (edge units).
DEFAULT_BOUNDS: dict[str, tuple[float, float]] = {
    "width_mm": (15.0, 50.0),
    "length_mm": (80.0, 140.0),
    "rise_s": (0.1, 0.5),
    "fall_s": (0.5, 1.0),
    "hold_s": (0.0, 1.0),
    "amplitude_deg": (10.0, MAX_STROKE_AMPLITUDE_DEG),
    "thickness_mm": (0.2, 0.8),
}
#: Varied unless asked otherwise (the source's design vector p).
DEFAULT_VARIABLES = ("width_mm", "length_mm", "rise_s", "fall_s", "hold_s")
#: May be added with ``--vary``.
OPTIONAL_VARIABLES = ("amplitude_deg", "thickness_mm")

#: Initial step size on the unit cube: a quarter of every range (cma's advice: ~1/4 of the domain).
DEFAULT_SIGMA0 = 0.25
#: Candidates per generation: twice cma's default for 5 parameters (8), to keep both cores busy
#: in the batched kernel and to search more globally.
DEFAULT_POPSIZE = 16
#: Simulations in all, by default: the paper grid's 384, for a like-for-like comparison.
DEFAULT_EVALUATIONS = 384
