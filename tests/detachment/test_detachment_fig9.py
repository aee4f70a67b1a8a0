"""Eq. 8 with the source's Figure 9 weight sets, from each start, against an exhaustive enumeration
that computes the wrench by hand from eq. 5 as printed (one layer), not by featherstar.robot.wrench."""

import itertools
import math

import pytest

from featherstar.detachment import detach_for_thrust
from featherstar.detachment.eq8 import SOURCE_FIG9_WEIGHTS
from featherstar.robot import Configuration, paper_robot, single_ring
from featherstar.swim.experiments import FIG9_STARTS

D = 0.06        # the preset's d [m], also its reference arm L
T = 1.0         # the preset's per-feather thrust [N]
#: Objective values are sums of a few terms of size ~1 (N): round-off ~1e-15; 1e-9 separates ties.
TIE = 1e-9


def eq5(c):
    """(T_tot [N], tau_pitch, tau_roll [N m]) of one layer, slots c[0..5] = c_1..c_6 (SPEC part B)."""
    c1, c2, c3, c4, c5, c6 = c
    return (T * sum(c), D * T * (c2 - c5 + (c4 + c6 - c1 - c3) / 2), D * math.sqrt(3) / 2 * T * (c3 + c4 - c1 - c6))


def objective(c, w, signed):
    t, pitch, roll = eq5(c)
    g = (lambda x: x / D) if signed else (lambda x: abs(x) / D)
    return w[0] * t + w[1] * g(roll) + w[2] * g(pitch)


def enumerate_best(start, w, signed):
    """All configurations reachable by shedding from ``start``: (best value, the configurations that reach it)."""
    on = [i for i, ch in enumerate(start) if ch == "1"]
    cands = []
    for keep in itertools.product([0, 1], repeat=len(on)):
        c = [0] * 6
        for i, k in zip(on, keep):
            c[i] = k
        cands.append(("".join(map(str, c)), objective(c, w, signed)))
    best = max(v for _, v in cands)
    return best, {s for s, v in cands if v > best - TIE}


@pytest.mark.parametrize("signed", [False, True])
@pytest.mark.parametrize("start", FIG9_STARTS)
@pytest.mark.parametrize("panel", list(SOURCE_FIG9_WEIGHTS))
def test_eq8_source_weights_match_exhaustive_enumeration(panel, start, signed):
    w = SOURCE_FIG9_WEIGHTS[panel]
    ring = single_ring(paper_robot(), 1)
    res = detach_for_thrust(Configuration.parse(ring, start), w, signed=signed)
    best, argmax = enumerate_best(start, w, signed)
    picked = str(res.after)
    assert objective([int(ch) for ch in picked], w, signed) == pytest.approx(best, abs=TIE)
    assert picked in argmax
    if len(argmax) == 1:
        assert picked == next(iter(argmax))
    # detachment only removes feathers
    assert all(not (a == "1" and b == "0") for a, b in zip(picked, start))


def test_source_weights_are_the_caption_s():
    # SPEC part B: [k_T, k_roll, k_pitch] = [0, 0, 1], [0, 0.1, -1], [0, -0.1, 1], [0, 1, 0]
    assert list(SOURCE_FIG9_WEIGHTS.values()) == [(0, 0, 1), (0, 0.1, -1), (0, -0.1, 1), (0, 1, 0)]
