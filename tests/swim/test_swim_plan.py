"""The planner sheds for a reason: a detachment must gain at least min_gain of the miss."""

import pytest

from featherstar.robot import Configuration, paper_robot
from featherstar.swim import SwimOptions
from featherstar.swim.plan import MIN_GAIN, plan, point_miss

# The case, shortened: a symmetric two-layer robot (preset trim: it pitches up) and a
# goal off to the side that no shed brings meaningfully closer.
OPTS = SwimOptions(duration=10.0, thrust_source="robot")
GOAL = (0.5, 0.5, 0.0)


def test_a_goal_no_shed_improves_sheds_nothing():
    c = Configuration.full(paper_robot())
    res = plan(c, point_miss(GOAL), OPTS, max_detach=2, n_times=2)
    assert res.shed_at_start == [] and res.events == []
    assert res.miss == res.miss_without
    # the best candidate was seen and refused for gaining less than MIN_GAIN of the miss
    assert res.declined is not None and 0 < res.declined["gain"] < MIN_GAIN
    assert res.trajectory.attrs["attached_end"] == str(c)


def test_without_threshold_the_same_goal_sheds():
    # the control: with min_gain 0 the greedy search sheds for the marginal gain (the old behaviour)
    c = Configuration.full(paper_robot())
    res = plan(c, point_miss(GOAL), OPTS, max_detach=1, n_times=2, min_gain=0.0)
    assert len(res.shed_at_start) + len(res.events) == 1
    assert res.miss < res.miss_without < res.miss * (1 + MIN_GAIN)


@pytest.mark.parametrize("bad", [-0.1, 1.0, float("nan")])
def test_bad_min_gain_refused(bad):
    with pytest.raises(ValueError, match="least gain"):
        plan(Configuration.full(paper_robot()), point_miss(GOAL), OPTS, min_gain=bad)


def test_cli_plan_min_gain_and_goal_figure(tmp_path, capsys):
    import json

    from featherstar.cli import main

    rc = main(["plan", "--goal", "0.5,0.5,0", "--duration", "10", "--thrust-source", "robot", "--max-detach", "1",
               "--times", "2", "--json", "--out", str(tmp_path)])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    assert d["shed_at_start"] == [] and d["detach"] == [] and d["min_gain"] == MIN_GAIN
    assert d["declined"]["gain"] < MIN_GAIN
    assert (tmp_path / "paths.png").stat().st_size > 1000
