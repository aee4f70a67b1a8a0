"""A sine and cosine that LLVM vectorises: Cody-Waite reduction by pi/2 and Taylor polynomials.

numba calls libm's sin and cos, one value at a time (its PyPI llvmlite has no vector math
library), and a loop that calls them is not vectorised. ``sincos_rows`` computes both over a
(rows, lanes) array in plain arithmetic: k = round(x 2 / pi), r = x - k pi / 2 with pi / 2 in
three parts of 33, 33 and 53 bits (k times each of the first two is exact for |k| < 2^20), then
the Taylor series of sin and cos on |r| <= pi / 4 to the terms r^17 / 17! and r^18 / 18! (the
first omitted terms are below 1e-19), and the quadrant k mod 4 picks and signs them. Within a
few units in the last place of math.sin and math.cos for |x| < 1e6 (tests/integrate/
test_sincos.py); beyond that the reduction loses digits (the chain's angles never get there:
a run is declared diverged long before).

It is compiled without ``reassoc``, which would let LLVM fold the three-part reduction back
into one product (and lose it); LLVM's inliner keeps each instruction's own flags, so callers
built with the models' FASTMATH do not change it.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numba

from featherstar.integrate import noalias


# pi to 60 digits, and pi / 2 split into three doubles: P1, P2 with their low 20 bits clear.
_PI = Fraction("3.14159265358979323846264338327950288419716939937510582097494")


def _head(x: Fraction, bits: int) -> float:
    """x rounded to ``bits`` significant bits (a double)."""
    e = math.frexp(float(x))[1]
    scale = Fraction(2) ** (bits - e)
    return float(Fraction(round(x * scale)) / scale)


_HALF_PI = _PI / 2
PIO2_1 = _head(_HALF_PI, 33)
PIO2_2 = _head(_HALF_PI - Fraction(PIO2_1), 33)
PIO2_3 = float(_HALF_PI - Fraction(PIO2_1) - Fraction(PIO2_2))
TWO_OVER_PI = float(2 / _PI)
# Taylor coefficients (-1)^k / (2k + 1)! and (-1)^k / (2k)!.
S1, S2, S3, S4, S5, S6, S7, S8 = (float(Fraction((-1) ** k, math.factorial(2 * k + 1))) for k in range(1, 9))
C1, C2, C3, C4, C5, C6, C7, C8, C9 = (float(Fraction((-1) ** k, math.factorial(2 * k))) for k in range(1, 10))

_FLAGS = {"contract", "nsz", "arcp"}


@numba.njit(cache=True, fastmath=_FLAGS, inline="always")
def sincos(x):
    """(sin x, cos x) of one float, branch-free (module docstring)."""
    k = math.floor(x * TWO_OVER_PI + 0.5)
    r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3
    z = r * r
    s = r + r * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * (S6 + z * (S7 + z * S8)))))))
    c = 1.0 + z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * (C6 + z * (C7 + z * (C8 + z * C9))))))))
    q = int(k) & 3
    sv = c if q & 1 else s
    cv = s if q & 1 else c
    if q & 2:
        sv = -sv
    if (q + 1) & 2:
        cv = -cv
    return sv, cv


@noalias.njit(cache=True, fastmath=_FLAGS)
def sincos_rows(x, s, c, rows):
    """s[i, l], c[i, l] = sin, cos of x[i, l] for i < rows (arrays (>= rows, lanes), C order;
    s and c must not overlap x or each other: the function is compiled ``noalias``)."""
    lanes = x.shape[1]
    for i in range(rows):
        for l in range(lanes):
            s[i, l], c[i, l] = sincos(x[i, l])
