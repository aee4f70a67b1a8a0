"""The chain's response to a unit frame acceleration (``featherstar.feather.frame_response``)
equals the difference of two full right-hand sides, for each unit, with and without the servo
model, in a frame that moves, spins and tilts."""

import numpy as np
import pytest

from featherstar.feather import FeatherParams, SimulationOptions
from featherstar.feather import layout
from featherstar.feather.chain import N_WORK, body_constants, rhs
from featherstar.feather.frame_response import UNIT_SPIN, UNIT_X, UNIT_Z, frame_unit_response
from featherstar.feather.simulate import kernel_inputs
from featherstar.stroke import ServoModel, Stroke

FIELD = {UNIT_X: layout.P_FRAME_ACC_X, UNIT_Z: layout.P_FRAME_ACC, UNIT_SPIN: layout.P_SPIN_ACC}


@pytest.mark.parametrize("servo", [None, ServoModel()])
@pytest.mark.parametrize("unit", [UNIT_X, UNIT_Z, UNIT_SPIN])
def test_unit_response_is_the_difference_of_two_right_hand_sides(unit, servo):
    f = FeatherParams(width=0.04, length=0.12)
    p, table = kernel_inputs(f, Stroke.from_deg(0.1, 0.5, 0.0), SimulationOptions(servo=servo))
    n = f.elements
    for field, value in ((layout.P_INFLOW, 0.03), (layout.P_INFLOW_X, -0.01), (layout.P_FRAME_ACC, 0.2),
                         (layout.P_FRAME_ACC_X, -0.1), (layout.P_SPIN, 0.4), (layout.P_SPIN_ACC, 0.3),
                         (layout.P_CENT_XX, -0.1), (layout.P_CENT_XZ, 0.05), (layout.P_CENT_ZZ, -0.2),
                         (layout.P_UP_X, 0.6), (layout.P_UP_Z, 0.8)):
        p[field] = value
    rng = np.random.default_rng(1)
    y = np.zeros(layout.state_size(n, servo is not None))
    y[:2 * n] = rng.normal(0.0, 0.3, 2 * n)
    if servo is not None:
        y[2 * n] = 0.2
    w = np.zeros((N_WORK, n))
    body_constants(p, n, w)
    d1, o1 = np.zeros_like(y), np.zeros(layout.N_OUT)
    q = p.copy()
    q[FIELD[unit]] += 1.0
    rhs(0, 0.03, y, q, table, n, d1, o1, w, w)
    d0, o0 = np.zeros_like(y), np.zeros(layout.N_OUT)
    rhs(0, 0.03, y, p, table, n, d0, o0, w, w)
    dd, do = np.zeros_like(y), np.zeros(layout.N_OUT)
    frame_unit_response(n, w, p, o0, unit, dd, do)
    assert np.abs(d1[n:2 * n] - d0[n:2 * n]).max() > 1.0            # the unit does move the chain
    np.testing.assert_allclose(dd, d1 - d0, rtol=0, atol=1e-9 * np.abs(d1).max())
    for c in (layout.OUT_FX, layout.OUT_FZ, layout.OUT_THRUST, layout.OUT_TORQUE):
        np.testing.assert_allclose(do[c], o1[c] - o0[c], rtol=0, atol=1e-12)
