"""How much the chain's discretisation moves a fit: refit at 2N, report the shift as a model error.

A value fitted with the N-element chain is the value that makes *that* chain match the data: a
finer chain, or the real feather, may want another. ``check_discretisation`` refits the same data
with 2N elements, starting from the N fit's answer, and gives the shift of each parameter.

The shift is an estimate of the N chain's discretisation error in the fitted value, not noise:
for an error falling as N^-p it is (1 - 2^-p) of that error (half of it for p = 1, three
quarters for p = 2). It is a systematic error the fit's std knows nothing of, so ``std_total``
adds it in quadrature to the std (the scaled one, ``FitResult.std_scaled``), as the GUM treats an
uncorrected systematic effect: a user who runs the model file at N gets an interval that holds
whether the truth is nearer the N or the 2N chain's answer.
"""

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from featherstar.calibrate.fit import FitResult, fit
from featherstar.calibrate.observations import Item
from featherstar.feather import SimulationOptions

log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class DiscretisationCheck:
    """The same fit at ``elements`` and at ``refined_elements`` (= 2 x elements).

    Attributes:
        names: the fitted parameters; best, best_refined: (P,) their values at N and 2N [edge units].
        shift: (P,) best_refined - best [edge units]: the model-error term.
        std_total: (P,) sqrt(std_scaled^2 + shift^2) [edge units] of the N fit.
        refined: the 2N fit itself.
    """

    names: tuple[str, ...]
    elements: int
    refined_elements: int
    best: np.ndarray
    best_refined: np.ndarray
    shift: np.ndarray
    std_total: np.ndarray
    refined: FitResult

    def summary(self) -> dict:
        """For JSON: per parameter the two values, the shift (absolute and relative) and std_total."""
        return {
            "elements": self.elements, "refined_elements": self.refined_elements,
            "best_refined": {n: float(v) for n, v in zip(self.names, self.best_refined)},
            "shift": {n: float(v) for n, v in zip(self.names, self.shift)},
            "relative_shift": {n: float(s / b) if b else None for n, s, b in zip(self.names, self.shift, self.best)},
            "std_total": {n: (float(v) if np.isfinite(v) else None) for n, v in zip(self.names, self.std_total)},
            "reduced_chi_square_refined": self.refined.reduced_chi_square,
            "converged_refined": self.refined.converged,
        }


def check_discretisation(measurements: Sequence[Item], result: FitResult, *, model=None,
                         options: SimulationOptions | None = None, cache: Path | None = None,
                         progress: Callable[[str], None] | None = None) -> DiscretisationCheck:
    """Refit ``result``'s parameters at twice its elements, from its best point (no scan: the
    basin is known), with the same data blocks, model, options and evaluation limit."""
    refined_n = 2 * result.elements
    log.info("calibrate: refitting at %d elements to measure the discretisation's effect", refined_n)
    refined = fit(measurements, result.names, model=model, options=options, start=[float(v) for v in result.best],
                  cache=cache, progress=progress, use=result.use, elements=refined_n,
                  max_nfev=result.max_evaluations)
    shift = refined.best - result.best
    std_total = np.sqrt(result.std_scaled ** 2 + shift ** 2)
    return DiscretisationCheck(result.names, result.elements, refined_n, result.best, refined.best, shift,
                               std_total, refined)
