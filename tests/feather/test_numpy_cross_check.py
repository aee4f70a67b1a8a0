"""The compiled kernel against an independent NumPy implementation of the same equations.

benchmarks/feather_numpy_baseline.py writes the model the way a researcher would by hand
(dense mass matrix from einsum, vectorised kinematics); at random states, including large
deflections and fast rates, both must give the same accelerations and thrust.
"""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from featherstar.feather import FeatherParams, SimulationOptions, kernel
from featherstar.feather.simulate import kernel_inputs
from featherstar.hydro import AIR, VACUUM, WATER, ConstantDrag, FlatPlateDrag
from featherstar.stroke import Stroke

_spec = importlib.util.spec_from_file_location(
    "feather_numpy_baseline", Path(__file__).parents[2] / "benchmarks" / "feather_numpy_baseline.py")
baseline = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = baseline  # dataclasses look their module up there
_spec.loader.exec_module(baseline)


@pytest.mark.parametrize("medium", [WATER, AIR, VACUUM], ids=lambda m: m.name)
@pytest.mark.parametrize("drag", [FlatPlateDrag(), ConstantDrag(1.7, 0.03)], ids=["flat-plate", "constant"])
@pytest.mark.parametrize("n", [2, 5, 10])
@pytest.mark.parametrize("inflow", [0.0, 0.03, -0.2], ids=lambda u: f"U{u:g}")
def test_kernel_matches_numpy_right_hand_side(medium, drag, n, inflow):
    f = FeatherParams(0.03, 0.11, elements=n)
    s = Stroke.from_deg(0.2, 0.4, 0.1)
    model = baseline.NumpyFeather(f, s, medium=medium, drag=drag, inflow=inflow)
    p, table = kernel_inputs(f, s, SimulationOptions(medium=medium, drag=drag, inflow=inflow))
    rng = np.random.default_rng(1234 + n)
    for _ in range(5):
        y = np.concatenate([rng.normal(0, 0.5, n), rng.normal(0, 4, n), [0.0, 0.0]])
        t = rng.uniform(0, s.period)
        dk, _ = kernel.evaluate(t, y, p, table, n)
        dn = model.rhs(t, y[: 2 * n + 1])
        # Same equations, different arithmetic order: agreement to ~1e-12 relative.
        np.testing.assert_allclose(dk[n:2 * n], dn[n:2 * n], rtol=1e-9, atol=1e-9 * np.abs(dn[n:2 * n]).max())
        assert dk[2 * n] == pytest.approx(dn[2 * n], rel=1e-9, abs=1e-12)
