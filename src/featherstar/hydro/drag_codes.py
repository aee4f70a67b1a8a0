"""Codes and the Reynolds-number grid of the compiled drag (``featherstar.hydro.drag_kernel``), apart
from the compiled code so that the drag models and command-line parsers import without numba.
"""

from __future__ import annotations

import numpy as np

KIND_POWER_LAW = 0
KIND_TABLE = 1

#: Uniform log10(Re) grid on which tables are resampled for the kernel: 1001 points, 0.01 decade.
TABLE_LOG10_RE_MIN = -3.0
TABLE_LOG10_RE_MAX = 7.0
TABLE_POINTS = 1001
TABLE_LOG10_RE_STEP = (TABLE_LOG10_RE_MAX - TABLE_LOG10_RE_MIN) / (TABLE_POINTS - 1)


def table_grid() -> np.ndarray:
    """(TABLE_POINTS,) the log10(Re) grid of kernel tables."""
    return np.linspace(TABLE_LOG10_RE_MIN, TABLE_LOG10_RE_MAX, TABLE_POINTS)
