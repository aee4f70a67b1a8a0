"""A real optimiser over the continuous design space: CMA-ES (``cma``) on batched simulations.

>>> from featherstar.optimize import SearchSpace, optimize       # doctest: +SKIP
>>> result = optimize(SearchSpace.default(), SweepOptions(), store, evaluations=384)

``space`` (bounds, edge units), ``objective`` (batched, store-backed evaluation with the servo's
hardware constraints), ``cmaes`` (the search loop), ``cli`` (``featherstar optimize``).
"""

from typing import TYPE_CHECKING

from featherstar.lazy import lazy_package

if TYPE_CHECKING:
    from featherstar.optimize.cmaes import OptimizeResult, optimize
    from featherstar.optimize.objective import Constraints
    from featherstar.optimize.space import Bound, SearchSpace

lazy_package(__name__, {
    "featherstar.optimize.cmaes": ("OptimizeResult", "optimize"),
    "featherstar.optimize.objective": ("Constraints",),
    "featherstar.optimize.space": ("Bound", "SearchSpace"),
})

__all__ = ["Bound", "Constraints", "OptimizeResult", "SearchSpace", "optimize"]
