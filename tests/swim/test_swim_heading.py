"""Heading from the direction of travel (featherstar.swim.heading) on closed-form trajectories."""

import math

import numpy as np
import pytest

from featherstar.swim.heading import travel_turns, velocity_from_positions

from . import trajectories as tr

#: Sampled tangents sum angles of chords: a full turn of N samples is off by O((2 pi / N)^2 / 24);
#: with >= 400 samples per turn that is < 1e-4 relative.
SAMPLED_TURN_REL = 1e-4


def test_straight_horizontal_run_has_zero_heading_change():
    _, _, v = tr.straight(heading_deg=30.0)
    r = travel_turns(v)
    assert r.heading_change_deg == pytest.approx(0.0, abs=1e-9)
    assert np.degrees(r.heading[0]) == pytest.approx(30.0, abs=1e-9)
    assert r.vertical_turn_deg == pytest.approx(0.0, abs=1e-9) and r.total_turn_deg == pytest.approx(0.0, abs=1e-6)
    assert r.heading_defined_fraction == 1.0 and r.heading_undefined_reason is None


@pytest.mark.parametrize("turns", [1.0, 2.5])
def test_horizontal_circle_turns_360_per_turn(turns):
    _, _, v = tr.helix(turns=turns, n=int(800 * turns) + 1)
    r = travel_turns(v)
    assert r.heading_change_deg == pytest.approx(360.0 * turns, rel=1e-9)   # exact: unwrapped atan2
    assert r.total_turn_deg == pytest.approx(360.0 * turns, rel=SAMPLED_TURN_REL)
    assert r.vertical_turn_deg == pytest.approx(0.0, abs=1e-9)
    # clockwise is negative
    r2 = travel_turns(v * np.array([1.0, -1.0, 1.0]))
    assert r2.heading_change_deg == pytest.approx(-360.0 * turns, rel=1e-9)


def test_vertical_climb_heading_is_undefined_not_a_number():
    _, _, v = tr.vertical_climb()
    r = travel_turns(v)
    assert r.heading_change_deg is None
    assert "vertical" in r.heading_undefined_reason and "mm/s" in r.heading_undefined_reason
    assert np.isnan(r.heading).all()
    assert np.degrees(np.nanmean(r.climb)) == pytest.approx(90.0, abs=2.0)   # jitter 2e-4 of 2e-2 m/s: < 1 deg
    d = r.as_dict()
    assert d["heading_change_deg"] is None and d["heading_defined_fraction"] == 0.0


def test_helix_heading_and_climb():
    # 1.5 turns of radius 0.1 m in 20 s (horizontal speed 47 mm/s) climbing at 20 mm/s
    _, _, v = tr.helix(turns=1.5, climb_speed=0.02)
    r = travel_turns(v)
    assert r.heading_change_deg == pytest.approx(540.0, rel=1e-9)
    vh = 0.1 * 2 * math.pi * 1.5 / 20.0
    assert np.degrees(r.climb[5]) == pytest.approx(math.degrees(math.atan2(0.02, vh)), abs=1e-9)
    assert r.vertical_turn_deg == pytest.approx(0.0, abs=1e-9)
    # the 3-D tangent sweeps less than the heading: cos(gamma) x 540 deg
    assert r.total_turn_deg == pytest.approx(540.0 * vh / math.hypot(vh, 0.02), rel=SAMPLED_TURN_REL)


def test_vertical_loop_turns_vertically_not_in_heading():
    _, _, v = tr.loop_then_straight()
    r = travel_turns(v)
    # the heading is +x on the way along, -x over the top: a gap (vertical travel) of 180 deg
    assert r.heading_gaps >= 1
    assert r.total_turn_deg == pytest.approx(360.0, rel=SAMPLED_TURN_REL)
    assert r.vertical_turn_deg == pytest.approx(0.0, abs=1e-6)


def test_heading_from_noisy_positions():
    # positions with 0.1 mm seeded noise (video-like), velocity by differences: a circle still reads 360
    t, p, _ = tr.helix(turns=1.0, n=401)
    rng = np.random.default_rng(11)
    p = p + rng.normal(0.0, 1e-4, p.shape)
    r = travel_turns(velocity_from_positions(t, p))
    # noise of 1e-4 m over 0.05 s steps is ~3 mm/s against 31 mm/s: heading noise ~0.1 rad per
    # frame, but the end-to-end change carries only two frames' noise: within 15 deg
    assert r.heading_change_deg == pytest.approx(360.0, abs=15.0)


def test_bad_shape_refused():
    with pytest.raises(ValueError, match=r"\(n, 3\)"):
        travel_turns(np.zeros((4, 2)))
