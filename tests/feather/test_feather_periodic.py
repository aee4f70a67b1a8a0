"""Remaining drift of cycle means (featherstar.feather.periodic) and ``--cycles auto``."""

import math

import numpy as np
import pytest

from featherstar.feather.periodic import cycles_needed, estimate_drift, remaining_drift


def geometric(limit, first_gap, ratio, n):
    """x_k = limit + first_gap r^k, k = 0..n-1: its limit is known."""
    return limit + first_gap * ratio ** np.arange(n)


@pytest.mark.parametrize("ratio", [0.64, 0.3, -0.5, 0.95])
def test_geometric_sequence_gives_its_limit(ratio):
    x = geometric(6.78e-3, 1.2e-3, ratio, 10)
    e = estimate_drift(x)
    # Aitken is exact for a geometric sequence; round-off of the differences only (1e-9 relative)
    assert e.limit == pytest.approx(6.78e-3, rel=1e-9)
    assert e.ratio == pytest.approx(ratio, rel=1e-9)
    assert e.remaining_drift == pytest.approx(abs(x[-1] - 6.78e-3) / 6.78e-3, rel=1e-6)


def test_issue_sequence_is_not_periodic():
    # the 192 x 25 mm feather with controller 1 (issue 13): 0.37 % change per cycle at cycle 10,
    # within 1 % of the last cycle (the old flag said periodic), about 0.6 % still to go
    x = [7.044, 6.945, 6.883, 6.844, 6.819]
    e = estimate_drift(x)
    assert abs(x[-1] - x[-2]) / x[-1] < 0.01
    assert 0.005 < e.remaining_drift < 0.008
    assert e.limit == pytest.approx(6.777, abs=0.01)


def test_noisy_geometric_sequence_close_to_its_limit():
    rng = np.random.default_rng(5)
    x = geometric(1.0, 0.1, 0.6, 12) + rng.normal(0.0, 1e-6, 12)
    # noise 1e-6 on differences of ~2e-4 at the end: ratio within ~1 %, limit within 1e-5
    assert estimate_drift(x).limit == pytest.approx(1.0, abs=1e-5)


def test_degenerate_sequences():
    assert estimate_drift([2.0, 2.0, 2.0]).remaining_drift == 0.0
    assert math.isinf(estimate_drift([1.0]).remaining_drift)
    assert math.isinf(estimate_drift([1.0, 1.1, 1.3, 1.7]).remaining_drift)   # growing changes
    assert estimate_drift([1.0, 1.01]).remaining_drift == pytest.approx(0.01 / 1.01)
    assert math.isinf(estimate_drift([1.0, float("nan"), 1.0]).remaining_drift)
    assert remaining_drift(np.stack([geometric(1, 0.1, 0.5, 6), np.full(6, 3.0)])).shape == (2,)


def test_cycles_needed_predicts_from_the_ratio():
    e = estimate_drift(geometric(1.0, 0.1, 0.5, 10))       # drift 0.1 * 0.5^9 = 2e-4
    assert cycles_needed(e, 10, 0.005, 80) == 10
    e = estimate_drift(geometric(1.0, 0.5, 0.8, 10))       # drift 0.5 * 0.8^9 = 0.067
    n = cycles_needed(e, 10, 0.005, 80)
    assert 0.5 * 0.8 ** (n - 1) < 0.005 * 0.9999            # enough cycles, with the margin
    assert cycles_needed(e, 10, 0.005, 15) == 15


def test_simulated_feather_auto_cycles_reach_the_tolerance():
    from featherstar.feather import FeatherParams, simulate
    from featherstar.feather.until_periodic import simulate_until_periodic
    from featherstar.stroke import Stroke

    f, s = FeatherParams(width=0.025, length=0.192), Stroke.from_deg(0.1, 0.5, 0.0)
    ten = simulate(f, s, cycles=10)
    assert not bool(ten.periodic) and float(ten.remaining_drift) > 0.005
    auto = simulate_until_periodic(f, s, cycles=10, tolerance=0.005)
    assert int(auto.attrs["cycles"]) > 10 and bool(auto.periodic) and float(auto.remaining_drift) <= 0.005
    # the limit estimated from 10 cycles agrees with the longer run's last cycle within the
    # longer run's own remaining drift plus 0.1 % (the sequence is only nearly geometric)
    lim = estimate_drift(ten["cycle_mean_thrust"].values).limit
    assert lim == pytest.approx(float(auto.mean_thrust), rel=float(auto.remaining_drift) + 1e-3)
    with pytest.raises(ValueError, match="tolerance"):
        simulate_until_periodic(f, s, tolerance=0.0)


def test_cli_cycles_auto(capsys):
    import json

    from featherstar.cli import main

    argv = ["feather", "thrust", "--width-mm", "25", "--length-mm", "192", "--rise", "0.1", "--fall", "0.5",
            "--hold", "0", "--cycles", "auto", "--json"]
    assert main(argv) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["cycles"] > 10 and d["remaining_drift"] <= 0.005 and d["periodic"]
    assert main(argv[:-3] + ["--cycles", "often"]) == 2    # argparse refuses it, exit 2
    assert "often" in capsys.readouterr().err
