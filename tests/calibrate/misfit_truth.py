"""Data that featherstar's 10-element chain cannot fit exactly, made apart from the fit's code path
(a direct ``simulate`` call, not ``calibrate.predict``): thrust of a truth E from

- a perturbed drag law: every design's drag scaled by its own factor 1 + ``drag_spread`` x N(0, 1)
  (a Reynolds or edge effect the model lacks), so the residuals exceed the standard errors by
  more than any E can remove;
- a finer chain (``elements`` 20): the converged answer the 10-element model misses by its
  discretisation error, which leaves no trace in the chi-square.

Each mean also gets Gaussian noise of its standard error (``REL_SIGMA`` of the thrust: the 0.9 %
of the outside check in issue 19).
"""

from __future__ import annotations

import numpy as np

from featherstar.calibrate.data import Measurement
from featherstar.feather import FeatherParams, SimulationOptions, simulate
from featherstar.stroke import Stroke

TRUE_MODULUS_GPA = 1.3
REL_SIGMA = 0.009
#: Three geometries x two strokes whose cycle-mean thrust is smooth in E near the truth (4 periods:
#: larger feathers with slow strokes have thrust that swings by tens of per cent over 0.1 GPa there).
GEOMETRIES = [(25.0, 120.0), (32.5, 130.0), (25.0, 140.0)]
STROKES = [Stroke(0.1, 0.5, 0.0), Stroke(0.2, 0.3, 0.1)]
CYCLES = 4


def misfit_measurements(seed: int, *, drag_spread: float = 0.0, elements: int = 10) -> list[Measurement]:
    """Six measurements of the truth with the defects above (seeded)."""
    rng = np.random.default_rng(seed)
    feathers, strokes = [], []
    for w, l in GEOMETRIES:
        for s in STROKES:
            drag = float(1.0 + drag_spread * rng.standard_normal())
            feathers.append(FeatherParams.from_mm(w, l, youngs_modulus=TRUE_MODULUS_GPA * 1e9, drag_scale=drag,
                                                  elements=elements))
            strokes.append(s)
    thrust = simulate(feathers, strokes, SimulationOptions(cycles=CYCLES)).mean_thrust.values
    return [Measurement(f.width * 1e3, f.length * 1e3, s, float(t * (1 + REL_SIGMA * rng.standard_normal())),
                        float(REL_SIGMA * abs(t)), source=f"misfit seed {seed}")
            for f, s, t in zip(feathers, strokes, thrust)]
