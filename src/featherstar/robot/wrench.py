"""The wrench of the attached feathers on the body, from positions (tau = r x F), and SPEC's M.

Body-frame wrench components are ordered [Fx, Fy, Fz, Mx, My, Mz]. The source's inputs are
u1 = [T_tot, tau_pitch, tau_roll] = [Fz, My, Mx] (roll about x, pitch about y), and
u1 = M u2 with u2 the per-feather thrust of each layer.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from featherstar.robot.configuration import Configuration
from featherstar.robot.layout import Robot

#: Rows of the 6-D wrench that make the source's u1 = [T_tot, tau_pitch, tau_roll].
U1_ROWS = (2, 4, 3)
U1_NAMES = ("T_tot", "tau_pitch", "tau_roll")
#: Wrench entries smaller than this times (number of slots x largest lever arm, or 1 for forces)
#: are round-off of sums like cos 60 + cos 300 - 1 and are set to exactly 0, so symmetric
#: configurations give exactly zero torque and rank tests see structural zeros.
SNAP_RTOL = 1e-12


def slot_wrenches(robot: Robot) -> np.ndarray:
    """(n_slots, 6) wrench of each slot's feather per unit thrust [N/N, N m/N], layer-major."""
    rows = []
    for layer in robot.layers:
        for slot in layer.slots:
            f = np.asarray(slot.direction)
            rows.append(np.concatenate([f, np.cross(slot.position, f)]))
    return np.array(rows)


def layer_matrix_from_vectors(robot: Robot, attached: np.ndarray) -> np.ndarray:
    """(..., 6, n_layers) wrench per unit layer thrust for a batch of (..., n_slots) 0/1 vectors."""
    per_slot = slot_wrenches(robot)                      # (n_slots, 6)
    owner = np.zeros((robot.n_slots, robot.n_layers))
    for k, (j, _, _) in enumerate(robot.flat_slots):
        owner[k, j] = 1.0
    a = np.asarray(attached, dtype=float)
    # W[..., c, j] = sum_k a[..., k] per_slot[k, c] owner[k, j]
    W = np.einsum("...k,kc,kj->...cj", a, per_slot, owner)
    arm = max(1.0, float(np.max(np.abs(per_slot[:, 3:]), initial=0.0)))
    scale = SNAP_RTOL * robot.n_slots * np.array([1.0, 1.0, 1.0, arm, arm, arm])
    return np.where(np.abs(W) < scale[:, None], 0.0, W)


def wrench_matrix(config: Configuration) -> np.ndarray:
    """(6, n_layers) body wrench per unit per-feather thrust of each layer [N/N, N m/N]."""
    return layer_matrix_from_vectors(config.robot, config.vector)


def input_matrix(config: Configuration) -> np.ndarray:
    """SPEC's M = d u1 / d u2: (3, n_layers), rows [T_tot, tau_pitch, tau_roll] per unit layer thrust."""
    return wrench_matrix(config)[list(U1_ROWS), :]


@dataclasses.dataclass(frozen=True)
class Wrench:
    """A body wrench [N, N m] in the body frame."""

    force: tuple[float, float, float]
    torque: tuple[float, float, float]

    @property
    def T_tot(self) -> float:
        """Total thrust along the body axis, Fz [N]."""
        return self.force[2]

    @property
    def tau_pitch(self) -> float:
        """Pitch torque about body y, My [N m]."""
        return self.torque[1]

    @property
    def tau_roll(self) -> float:
        """Roll torque about body x, Mx [N m]."""
        return self.torque[0]

    def as_dict(self) -> dict[str, float | list[float]]:
        """JSON form: T_tot [N], tau_pitch and tau_roll [N m], the force (3,) [N] and torque (3,) [N m]."""
        return {"T_tot": self.T_tot, "tau_pitch": self.tau_pitch, "tau_roll": self.tau_roll,
                "force_N": list(self.force), "torque_N_m": list(self.torque)}


def wrench(config: Configuration, layer_thrusts=None) -> Wrench:
    """Total wrench for per-feather layer thrusts (n_layers,) [N] (default: the robot's)."""
    t = config.robot.layer_thrusts if layer_thrusts is None else np.asarray(layer_thrusts, dtype=float)
    if t.shape != (config.robot.n_layers,):
        raise ValueError(f"need {config.robot.n_layers} layer thrusts, got {t.tolist()!r}")
    w = wrench_matrix(config) @ t
    return Wrench((float(w[0]), float(w[1]), float(w[2])), (float(w[3]), float(w[4]), float(w[5])))


def eq5_wrench(C: np.ndarray, layer_thrusts, d: float) -> np.ndarray:
    """The source's eq. 5 as printed: (3,) [T_tot, tau_pitch, tau_roll] for C (6, n_s) 0/1.

    Independent of slot positions; the test of :func:`input_matrix` against it is the check that
    the preset's slot angles reproduce the source's numbering.
    """
    C = np.asarray(C, dtype=float)
    T = np.asarray(layer_thrusts, dtype=float)
    c1, c2, c3, c4, c5, c6 = C
    t_tot = float(np.sum(C @ T))
    pitch = d * float(np.sum(T * (c2 - c5 + (c4 + c6 - c1 - c3) / 2)))
    roll = d * np.sqrt(3) / 2 * float(np.sum(T * (c3 + c4 - c1 - c6)))
    return np.array([t_tot, pitch, roll])
