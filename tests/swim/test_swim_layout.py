"""The swim kernel's packed inputs: body vector round-trip, SwimInputs dtypes, mode codes."""

import numpy as np
import pytest

from featherstar.robot import Configuration, paper_robot
from featherstar.swim import SwimOptions, layout
from featherstar.swim.simulate import MODES, _setup, _tables


def test_body_vector_round_trip():
    body = layout.pack_body(0.8, 0.75, 9.8, (0.001, -0.002, 0.01), np.arange(6.0), np.arange(6.0) + 10)
    assert body.shape == (layout.N_BODY,)
    assert body[layout.B_MASS] == 0.8 and body[layout.B_DISPLACED_MASS] == 0.75 and body[layout.B_GRAVITY] == 9.8
    assert body[layout.B_BUOYANCY_CENTRE + 2] == 0.01
    assert body[layout.B_LINEAR_DAMPING + 5] == 5.0 and body[layout.B_QUADRATIC_DAMPING] == 10.0
    b = layout.unpack_body(body)
    np.testing.assert_array_equal(layout.pack_body(*b), body)
    np.testing.assert_array_equal(b.quadratic_damping, np.arange(6.0) + 10)
    with pytest.raises(ValueError, match="shape"):
        layout.unpack_body(np.zeros(17))


def test_setup_packs_a_configuration_with_the_kernel_dtypes():
    c = Configuration.parse(paper_robot(), "111111,011111")
    tables, _ = _tables(c, SwimOptions(thrust_source="robot"))
    a = _setup(c, np.array([True, False]), tables)
    assert isinstance(a, layout.SwimInputs)
    k = a.pos.shape[0]
    assert k == 11 and a.centre.shape == a.normal.shape == a.radial.shape == (k, 3) and a.cdrag.shape == (k, 2)
    assert a.layer.dtype == a.on.dtype == a.nsamp.dtype == np.int64
    assert a.on.tolist() == [1, 0]
    np.testing.assert_allclose(a.M @ a.Minv, np.eye(6), atol=1e-12)
    assert all(v.flags.c_contiguous for v in a)


def test_mode_codes_are_defined_once():
    assert MODES == tuple(layout.MODES) == ("free", "rod")
    assert layout.MODES["rod"] == layout.MODE_ROD != layout.MODE_FREE
