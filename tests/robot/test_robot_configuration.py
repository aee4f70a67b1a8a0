"""Configuration strings: parsing, formatting, errors."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from featherstar.robot import Configuration, paper_robot

ROBOT = paper_robot()


def test_issue_example_layer2_lost_slot1():
    c = Configuration.parse(ROBOT, "111111,011111")
    C = c.matrix
    assert C.shape == (6, 2)
    assert C[0, 1] == 0 and C.sum() == 11            # slot 1 of layer 2 is empty
    assert str(c) == "111111,011111"


@settings(max_examples=50, deadline=None, derandomize=True)
@given(st.lists(st.booleans(), min_size=12, max_size=12))
def test_round_trip(bits):
    c = Configuration(ROBOT, tuple(bits))
    assert Configuration.parse(ROBOT, str(c)) == c


@pytest.mark.parametrize("text, named", [("11111,011111", "11111"), ("111111,0111a1", "'a'"),
                                         ("111111", "1 layer"), ("111111,111111,111111", "3 layer"),
                                         ("111111,1111111", "1111111")])
def test_bad_strings_are_refused_with_the_value(text, named):
    with pytest.raises(ValueError, match=named):
        Configuration.parse(ROBOT, text)


def test_shed_only_removes_and_refuses_empty_slots():
    c = Configuration.parse(ROBOT, "111111,011111")
    assert str(c.shed([(1, 4)])) == "111011,011111"
    with pytest.raises(ValueError, match="slot 1 of layer 2"):
        c.shed([(2, 1)])
    with pytest.raises(ValueError, match="no slot 7"):
        c.shed([(1, 7)])
    shed = [(1, 4), (2, 3)]
    after = c.shed(shed)
    assert after.detached_from(c) == shed
    assert np.all(after.vector <= c.vector)
