"""One flexible feather flapping in water: parameters, chain dynamics, thrust, modes, statics.

>>> from featherstar.feather import FeatherParams, simulate
>>> from featherstar.stroke import Stroke
>>> ds = simulate(FeatherParams(width=0.04, length=0.12), Stroke.from_deg(0.1, 0.5, 0.0))
>>> float(ds.mean_thrust)  # N, last cycle  # doctest: +SKIP
"""

from typing import TYPE_CHECKING

from featherstar.lazy import lazy_package

if TYPE_CHECKING:
    from featherstar.feather.modes import natural_frequencies
    from featherstar.feather.params import FeatherParams
    from featherstar.feather.simulate import MODEL_VERSION, SimulationOptions, simulate
    from featherstar.feather.statics import StaticShape, node_positions, static_equilibrium

lazy_package(__name__, {
    "featherstar.feather.modes": ("natural_frequencies",),
    "featherstar.feather.params": ("FeatherParams",),
    "featherstar.feather.simulate": ("MODEL_VERSION", "SimulationOptions", "simulate"),
    "featherstar.feather.statics": ("StaticShape", "node_positions", "static_equilibrium"),
})

__all__ = [
    "FeatherParams", "MODEL_VERSION", "SimulationOptions", "StaticShape", "natural_frequencies",
    "node_positions", "simulate", "static_equilibrium",
]
