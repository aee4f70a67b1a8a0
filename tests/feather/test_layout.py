"""The feather kernel's packed row: pack/unpack round-trip and the index constants' meaning."""

import numpy as np
import pytest

from featherstar.feather import layout
from featherstar.feather.simulate import SimulationOptions, kernel_inputs
from featherstar.feather.params import FeatherParams
from featherstar.hydro.drag_kernel import KIND_POWER_LAW
from featherstar.stroke import SHAPES, ServoModel, Stroke

# Each index constant and the ChainRow field it must address.
INDEX = {
    "P_LE": "element_length", "P_M": "element_mass", "P_MA": "element_added_mass",
    "P_WNET": "element_net_weight", "P_K": "joint_stiffness", "P_ETA": "damping_time",
    "P_RHO": "fluid_density", "P_WIDTH": "width", "P_NU": "kinematic_viscosity", "P_DKIND": "drag_kind",
    "P_CN0": "cn0", "P_CN1": "cn1", "P_CT0": "ct0", "P_CT1": "ct1", "P_RISE": "rise", "P_FALL": "fall",
    "P_HOLD": "hold", "P_AMP": "amplitude", "P_SHAPE": "shape", "P_SERVO": "servo",
    "P_W0": "servo_no_load_speed", "P_TSTALL": "servo_stall_torque", "P_BW": "servo_bandwidth",
    "P_NRISE": "rise_steps", "P_NHOLD": "hold_steps", "P_NFALL": "fall_steps", "P_CYCLES": "cycles",
    "P_TOL": "tolerance", "P_ERR_RATE": "error_rate_scale", "P_INFLOW": "inflow", "P_FRAME_ACC": "frame_acceleration",
    "P_INFLOW_X": "inflow_radial", "P_FRAME_ACC_X": "frame_acceleration_radial", "P_SPIN": "frame_spin",
    "P_SPIN_ACC": "frame_spin_acceleration", "P_CENT_XX": "frame_centripetal_xx", "P_CENT_XZ": "frame_centripetal_xz",
    "P_CENT_ZZ": "frame_centripetal_zz", "P_UP_X": "up_radial", "P_UP_Z": "up_axial",
}


def test_index_constants_address_their_fields():
    assert len(INDEX) == layout.N_PARAMS == len(layout.ChainRow._fields)
    for const, field in INDEX.items():
        assert layout.ChainRow._fields[getattr(layout, const)] == field


def test_pack_unpack_round_trip():
    fields = {name: float(i) + 0.5 for i, name in enumerate(layout.ChainRow._fields)}
    for name in ("drag_kind", "shape", "servo", "rise_steps", "hold_steps", "fall_steps", "cycles"):
        fields[name] = 3
    row = layout.pack(**fields)
    assert row.shape == (layout.N_PARAMS,) and row.dtype == float
    back = layout.unpack(row)
    assert back._asdict() == fields
    np.testing.assert_array_equal(layout.pack(**back._asdict()), row)
    assert isinstance(back.cycles, int) and isinstance(back.width, float)


def test_pack_needs_every_field_and_unpack_the_right_shape():
    with pytest.raises(TypeError):
        layout.pack(element_length=0.01)
    with pytest.raises(ValueError, match="shape"):
        layout.unpack(np.zeros(layout.N_PARAMS - 1))


def test_simulator_row_carries_the_design():
    f = FeatherParams(0.04, 0.12)
    s = Stroke.from_deg(0.1, 0.5, 0.0, shape="linear")
    row, table = kernel_inputs(f, s, SimulationOptions(servo=ServoModel(), cycles=3))
    r = layout.unpack(row)
    assert r.element_length == f.element_length and r.width == f.width
    assert (r.rise, r.fall, r.hold, r.amplitude) == (s.rise, s.fall, s.hold, s.amplitude)
    assert r.shape == SHAPES["linear"] and r.drag_kind == KIND_POWER_LAW
    assert r.servo == layout.SERVO_ON and r.servo_bandwidth == ServoModel().bandwidth
    assert r.cycles == 3 and r.rise_steps > 0 and r.hold_steps == 0
    assert table.shape[0] == 2
    assert layout.state_size(f.elements, servo=True) == 2 * f.elements + 3
