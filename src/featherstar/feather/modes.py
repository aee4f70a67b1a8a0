"""Small-amplitude natural frequencies of the clamped feather (drag off, about the straight shape)."""

from __future__ import annotations

import math

import numpy as np

from featherstar.feather.linear import straight_frequencies
from featherstar.feather.params import FeatherParams
from featherstar.hydro.medium import WATER, Medium


def natural_frequencies(feather: FeatherParams, medium: Medium = WATER, added_mass: bool = True) -> np.ndarray:
    """(N,) natural frequencies [Hz], ascending, of K q = omega^2 M q about the straight shape.

    In a fluid the strip-theory added mass (normal motion and its rotary part) is included unless
    ``added_mass`` is False; gravity's small geometric stiffness is left out.
    """
    return np.array(straight_frequencies(feather, medium, added_mass)) / (2.0 * math.pi)
