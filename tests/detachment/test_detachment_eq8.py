"""Eq. 8 (directional thrust): hand cases on the preset, readings, limits, errors."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from featherstar.detachment import detach_for_thrust, parse_weights
from featherstar.robot import Configuration, paper_robot, regular_robot, single_ring

ROBOT = paper_robot()


def test_straight_weights_shed_the_feather_opposite_the_gap():
    # 111111,011111: layer 2 lacks slot 1 (at 300 deg); slot 4 (120 deg) is opposite. Shedding it
    # leaves both layers balanced: J = 10 - 0 - 0 beats keeping it (11 - 0.5 - 0.866 = 9.63).
    res = detach_for_thrust(Configuration.parse(ROBOT, "111111,011111"), "1,-1,-1")
    assert res.as_dict()["shed"] == [[2, 4]]
    assert res.as_dict()["attached_after"] == "111111,011011"
    assert res.value_after["objective"] == pytest.approx(10.0)
    assert res.value_before["objective"] == pytest.approx(11 - 0.5 - np.sqrt(3) / 2)


def test_pure_thrust_sheds_nothing():
    res = detach_for_thrust(Configuration.parse(ROBOT, "111111,011111"), (1, 0, 0))
    assert res.shed == []


def test_signed_reading_keeps_positive_roll_arms():
    # signed roll: roll arms d sqrt3/2 (-1, 0, 1, 1, 0, -1); shed slots 1 and 6, keep the zero-arm
    # slots 2 and 5 (ties go to fewer shed).
    res = detach_for_thrust(Configuration.full(ROBOT), (0, 1, 0), signed=True)
    assert res.as_dict()["attached_after"] == "011110,011110"
    assert res.value_after["objective"] == pytest.approx(4 * np.sqrt(3) / 2)
    # magnitude reading may use either sign; same optimum value
    mag = detach_for_thrust(Configuration.full(ROBOT), (0, 1, 0))
    assert mag.value_after["objective"] == pytest.approx(4 * np.sqrt(3) / 2)
    assert res.settings["reading"] == "signed" and mag.settings["reading"] == "magnitude"


def test_single_ring_pitch_turn():
    ring = single_ring(ROBOT)
    res = detach_for_thrust(Configuration.full(ring), (0, -1, 1))
    # keep 2, 4, 6: pitch d (1 + 1/2 + 1/2) = 2 d, roll d sqrt3/2 (0 + 1 - 1) = 0
    assert str(res.after) == "010101"
    assert res.value_after["objective"] == pytest.approx(2.0)


def test_max_shed_limit_and_errors():
    c = Configuration.full(ROBOT)
    res = detach_for_thrust(c, (0, 0, 1), max_shed=2)
    assert len(res.shed) <= 2
    full = detach_for_thrust(c, (0, 0, 1))
    assert len(full.shed) > 2                       # the limit is binding here
    with pytest.raises(ValueError, match="13"):
        detach_for_thrust(c, (1, 0, 0), max_shed=13)
    with pytest.raises(ValueError, match="'1,2'"):
        parse_weights("1,2")
    with pytest.raises(ValueError, match="x"):
        parse_weights("1,x,2")
    with pytest.raises(ValueError, match="-1"):
        detach_for_thrust(c, (1, 0, 0), max_shed=-1)


@settings(max_examples=30, deadline=None, derandomize=True)
@given(bits=st.lists(st.booleans(), min_size=12, max_size=12),
       w=st.tuples(*[st.floats(-2, 2, allow_nan=False)] * 3), signed=st.booleans())
def test_detachment_only_removes_and_never_loses_objective(bits, w, signed):
    c = Configuration(ROBOT, tuple(bits))
    res = detach_for_thrust(c, w, signed=signed)
    assert np.all(res.after.vector <= c.vector)
    assert res.value_after["objective"] >= res.value_before["objective"] - 1e-12


@pytest.mark.validation
def test_signed_reading_on_a_large_robot_matches_the_separable_closed_form():
    # signed eq. 8 is linear in c: the optimum sheds exactly the feathers whose own contribution
    # k . (T, roll/L, pitch/L) is negative. An independent truth for the beam search at 72 slots.
    rng = np.random.default_rng(11)
    robot = regular_robot(6, 12, offset_deg=5.0, thrusts=rng.uniform(0.5, 1.5, 6))
    for _ in range(3):
        w = rng.uniform(-1, 1, 3)
        c = Configuration(robot, tuple(rng.random(72) < 0.8))
        res = detach_for_thrust(c, w, signed=True, method="beam")
        contrib = []
        for _, layer, s in robot.flat_slots:
            T = layer.thrust
            pos = s.position
            contrib.append(w[0] * T + w[1] * pos[1] * T / robot.reference_arm - w[2] * pos[0] * T / robot.reference_arm)
        expect = np.array(c.attached) & (np.array(contrib) >= -1e-12)
        assert np.array_equal(np.array(res.after.attached), expect)
