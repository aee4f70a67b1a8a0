"""Scalable search (beam + local moves) against exhaustive search on mid-sized robots; eq. 9."""

import numpy as np
import pytest

from featherstar.controllability.analysis import BatchAnalyzer
from featherstar.detachment import beam, detach_for_controllability, detach_for_thrust, exhaustive, thrust_objective
from featherstar.detachment.search import count_candidates
from featherstar.robot import Configuration, paper_robot, regular_robot

ROBOT = paper_robot()


def test_exhaustive_counts_every_candidate():
    a = np.ones(12, dtype=bool)
    res = exhaustive(a, lambda b: b.sum(axis=1, keepdims=True).astype(float), [0.5])
    assert res.n_evaluated == 4096
    assert res.attached.all()                                   # more feathers scores more
    assert count_candidates(12, 2) == 1 + 12 + 66
    lim = exhaustive(a, lambda b: -b.sum(axis=1, keepdims=True).astype(float), [0.5], max_shed=2)
    assert lim.attached.sum() == 10 and lim.n_evaluated == 79


@pytest.mark.validation
def test_beam_matches_exhaustive_eq8_magnitude_on_mid_sized_robots():
    # magnitude eq. 8 with negative torque weights is a balancing (subset-sum-like) problem: the
    # case where greedy search can fail. 3 layers x 6 slots = 2^18 candidates.
    rng = np.random.default_rng(8)
    robot = regular_robot(3, 6, offset_deg=25.0, thrusts=[1.0, 0.7, 1.3])
    for _ in range(6):
        w = np.array([rng.uniform(0, 1), -rng.uniform(0, 2), -rng.uniform(0, 2)])
        a0 = rng.random(18) < 0.9

        def f(b):
            return thrust_objective(robot, b, w)[:, None]

        e = exhaustive(a0, f, [1e-9])
        b = beam(a0, f, [1e-9])
        assert b.keys[0] == pytest.approx(e.keys[0], abs=1e-9)
        assert b.n_evaluated < e.n_evaluated / 5


@pytest.mark.validation
def test_beam_matches_exhaustive_eq9_on_mid_sized_robot():
    rng = np.random.default_rng(9)
    robot = regular_robot(3, 5, offset_deg=40.0)
    for model in ("paper", "consistent"):
        an = BatchAnalyzer(robot, model)

        def f(b):
            return np.stack([an(b)["rank"].astype(float), an(b)["logdet"]], axis=1)

        for _ in range(2):
            a0 = rng.random(15) < 0.9
            e = exhaustive(a0, f, [0.5, 1e-9])
            b = beam(a0, f, [0.5, 1e-9], width=16)
            assert b.keys[0] == e.keys[0]
            assert b.keys[1] == pytest.approx(e.keys[1], abs=1e-6)


def test_eq9_on_preset_reaches_the_maximum_ranks():
    # two inputs: at most 8 (paper: two largest Jordan blocks of size 4) and 6 (consistent)
    c = Configuration.parse(ROBOT, "111111,011111")
    p = detach_for_controllability(c, "paper")
    q = detach_for_controllability(c, "consistent")
    assert p.value_before["rank"] == 6 and p.value_after["rank"] == 8
    assert q.value_before["rank"] == 4 and q.value_after["rank"] == 6
    assert np.all(p.after.vector <= c.vector)
    # ties broken by the measure: no other rank-8 subset has a larger logdet
    an = BatchAnalyzer(ROBOT, "paper")
    from featherstar.detachment.search import _subsets
    allc = np.vstack(list(_subsets(np.array(c.attached), None)))
    m = an(allc)
    assert p.value_after["gramian"]["logdet"] == pytest.approx(m["logdet"][m["rank"] == 8].max(), abs=1e-9)


def test_eq9_full_symmetric_robot_must_shed_to_gain_rank():
    res = detach_for_controllability(Configuration.full(ROBOT), "paper", max_shed=1)
    assert res.value_before["rank"] == 2
    assert res.value_after["rank"] == 6               # one shed: thrust (2) + one torque chain (4)
    res2 = detach_for_controllability(Configuration.full(ROBOT), "paper", max_shed=2)
    assert res2.value_after["rank"] == 8              # one feather from each layer, not opposite


def test_large_robot_beam_runs():
    rng = np.random.default_rng(10)
    robot = regular_robot(6, 12, offset_deg=7.0, thrusts=rng.uniform(0.5, 1.5, 6))
    c = Configuration(robot, tuple(rng.random(72) < 0.85))
    res = detach_for_thrust(c, (1, -1, -1))
    assert res.method == "beam"
    assert res.value_after["objective"] >= res.value_before["objective"]
    res9 = detach_for_controllability(c, "paper", width=4, max_shed=3, method="beam")
    assert res9.method == "beam" and res9.value_after["rank"] >= res9.value_before["rank"]


def test_bad_method_named():
    with pytest.raises(ValueError, match="greedy"):
        detach_for_thrust(Configuration.full(ROBOT), (1, 0, 0), method="greedy")
