"""The feather kernel's packed data: its parameter row, state vector and output channels.

A design enters the compiled kernel as one float row (N_PARAMS,) so that a batch is one
contiguous (designs, N_PARAMS) array split over cores; ``pack`` builds the row from named fields
and ``unpack`` reads it back as a ``ChainRow``. The P_* constants index the row (the kernel reads
them as compile-time constants). Mode fields hold integer codes: drag kind
(``featherstar.hydro.drag_kernel.KIND_*``), ramp shape (``featherstar.stroke.SHAPES``) and servo
(SERVO_OFF, SERVO_ON).

State y of a chain of n bodies (``state_size``): body angles theta (n,) [rad], their rates
(n,) [rad/s], the servo's root angle phi [rad] (with a servo only), then the time integrals of
thrust [N s] and of actuator power [J].

Output channels per sample (N_OUT,): OUT_FX, OUT_FZ root force x, z [N] (of the feather on its
root), OUT_THRUST thrust [N] (z force less the static net weight), OUT_TORQUE actuator torque
[N m], OUT_ANGLE root angle [rad], OUT_RATE root rate [rad/s], OUT_TIME time [s].
"""

from __future__ import annotations

from typing import NamedTuple, get_type_hints

import numpy as np

SERVO_OFF = 0
SERVO_ON = 1


class ChainRow(NamedTuple):
    """One design's kernel parameters, in row order (per full element unless said otherwise).

    Attributes:
        element_length: l_e = L / N [m].
        element_mass: plastic mass rho_s w t l_e [kg].
        element_added_mass: strip-theory added mass rho_f pi (w/2)^2 l_e [kg] (0 when off).
        element_net_weight: (rho_s - rho_f) w t l_e g [N].
        joint_stiffness: rotational spring k = EI / l_e [N m/rad].
        damping_time: Kelvin-Voigt time of each spring's parallel damper [s] (0: none).
        fluid_density: rho_f [kg/m^3] (0: no drag, no added mass).
        width: feather width w [m] (sets the Reynolds number).
        kinematic_viscosity: nu [m^2/s] (1 where the medium has none).
        drag_kind: KIND_POWER_LAW or KIND_TABLE.
        cn0, cn1, ct0, ct1: power-law drag C_n = cn0 + cn1 / sqrt(Re), C_t = ct0 + ct1 / sqrt(Re).
        rise, fall, hold: stroke durations [s]; amplitude [rad]; shape: ramp shape code.
        servo: SERVO_ON (root driven through the servo model) or SERVO_OFF (exact root).
        servo_no_load_speed [rad/s], servo_stall_torque [N m], servo_bandwidth [1/s]: the servo
            model (ignored with SERVO_OFF).
        rise_steps, hold_steps, fall_steps: RK4 steps in the rise, each hold and the fall.
        cycles: stroke periods to integrate.
        tolerance: local error tolerance of the adaptive ROS34PW2 (relative, with unit scales
            1 rad and 1 rad/s; ``featherstar.feather.rosenbrock.error_norm``); the step counts
            then give only its first step. Unused by the fixed-step methods.
        error_rate_scale: the absolute scale of the rates in that error norm [rad/s].
        inflow: speed U [m/s] of a uniform stream along the thrust axis (z), flowing against the
            thrust (the water moves at -U z relative to the root, as the robot's forward motion
            makes it); 0 in still water. Drag and added mass see the velocity relative to it.
        frame_acceleration: acceleration [m/s^2] of the root's frame along the thrust axis (z):
            the swimming body's, when the feather rides it (``featherstar.swim.flexible``); 0 on a
            fixed rig. Every body's absolute acceleration then has it added, so its plastic and
            added mass feel it, and the root force and torque are those of the absolute motion.
        inflow_radial, frame_acceleration_radial: the same along the radial axis (x) [m/s], [m/s^2].
        frame_spin, frame_spin_acceleration: the root frame's rate [rad/s] and angular
            acceleration [rad/s^2] about the plane's normal, in the sense in which theta grows (a
            riding feather's plane turns with the body; the chain's angles stay the frame's).
        frame_centripetal_xx, frame_centripetal_xz, frame_centripetal_zz: the in-plane part of the
            frame's centripetal acceleration w x (w x r) = C r, as the symmetric C [1/s^2] (the
            frame's full rotation w may lie outside the plane's normal).
        up_radial, up_axial: world up in the chain's frame (x, z); net weight acts along -up.
            (0, 1) on the rig (thrust up); a riding feather's changes with the body's attitude.
    """

    element_length: float
    element_mass: float
    element_added_mass: float
    element_net_weight: float
    joint_stiffness: float
    damping_time: float
    fluid_density: float
    width: float
    kinematic_viscosity: float
    drag_kind: int
    cn0: float
    cn1: float
    ct0: float
    ct1: float
    rise: float
    fall: float
    hold: float
    amplitude: float
    shape: int
    servo: int
    servo_no_load_speed: float
    servo_stall_torque: float
    servo_bandwidth: float
    rise_steps: int
    hold_steps: int
    fall_steps: int
    cycles: int
    tolerance: float
    error_rate_scale: float
    inflow: float
    frame_acceleration: float
    inflow_radial: float
    frame_acceleration_radial: float
    frame_spin: float
    frame_spin_acceleration: float
    frame_centripetal_xx: float
    frame_centripetal_xz: float
    frame_centripetal_zz: float
    up_radial: float
    up_axial: float


# Row indices, in ChainRow's field order.
P_LE, P_M, P_MA, P_WNET, P_K, P_ETA, P_RHO, P_WIDTH, P_NU = range(9)
P_DKIND, P_CN0, P_CN1, P_CT0, P_CT1 = range(9, 14)
P_RISE, P_FALL, P_HOLD, P_AMP, P_SHAPE = range(14, 19)
P_SERVO, P_W0, P_TSTALL, P_BW = range(19, 23)
P_NRISE, P_NHOLD, P_NFALL, P_CYCLES, P_TOL, P_ERR_RATE, P_INFLOW, P_FRAME_ACC = range(23, 31)
P_INFLOW_X, P_FRAME_ACC_X, P_SPIN, P_SPIN_ACC, P_CENT_XX, P_CENT_XZ, P_CENT_ZZ, P_UP_X, P_UP_Z = range(31, 40)
#: The fields of a chain riding a moving frame, and their values on a fixed rig (a row's default).
FRAME_FIELDS = {"inflow": 0.0, "frame_acceleration": 0.0, "inflow_radial": 0.0, "frame_acceleration_radial": 0.0,
                "frame_spin": 0.0, "frame_spin_acceleration": 0.0, "frame_centripetal_xx": 0.0,
                "frame_centripetal_xz": 0.0, "frame_centripetal_zz": 0.0, "up_radial": 0.0, "up_axial": 1.0}
N_PARAMS = len(ChainRow._fields)

OUT_FX, OUT_FZ, OUT_THRUST, OUT_TORQUE, OUT_ANGLE, OUT_RATE, OUT_TIME = range(7)
N_OUT = 7

_INT_FIELDS = {name for name, kind in get_type_hints(ChainRow).items() if kind is int}


def pack(**fields) -> np.ndarray:
    """(N_PARAMS,) float row from every ChainRow field by name (raises TypeError if one is
    missing or unknown)."""
    return np.array(ChainRow(**fields), dtype=float)


def unpack(row: np.ndarray) -> ChainRow:
    """The named fields of a (N_PARAMS,) row; codes, step counts and cycles as ints."""
    if np.shape(row) != (N_PARAMS,):
        raise ValueError(f"feather kernel row must have shape ({N_PARAMS},), got {np.shape(row)}")
    return ChainRow._make(int(v) if name in _INT_FIELDS else float(v) for name, v in zip(ChainRow._fields, row))


def state_size(n: int, servo: bool) -> int:
    """Length of the state vector of a chain of n bodies (see the module docstring)."""
    return 2 * n + (1 if servo else 0) + 2
