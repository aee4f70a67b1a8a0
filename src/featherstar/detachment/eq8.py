"""Eq. 8, directional thrust: shed the feathers that maximise k_T T_tot + k_roll g(tau_roll) +
k_pitch g(tau_pitch).

The printed equation is missing from the source; its use with weights [1, -1, -1] "to penalise
turning" only makes sense with magnitudes, so g(tau) = |tau| / L is the default reading and the
signed reading g(tau) = tau / L is an option. L is the robot's reference arm (the preset's d,
0.06 m), which makes torques commensurable with forces: without it, [1, -1, -1] on N and N m
would weigh a torque of one feather at d as 6 % of its thrust, and eq. 8 would never shed the
asymmetric feather the source sheds.

Ties (equal objective) go to the configuration whose layers are each balanced: the second key is
-sum_j T_j (|tau_roll,j| + |tau_pitch,j|) / L over layers j. Torques that cancel between layers
give the same total wrench but turn the robot as soon as the layer thrusts differ (a layer
switched off, or pulsing out of phase), so "both layers push the same way" is preferred.
"""

from __future__ import annotations

import numpy as np

from featherstar.detachment.result import DetachmentResult
from featherstar.detachment.search import check_max_shed, search
from featherstar.robot.configuration import Configuration
from featherstar.robot.layout import Robot
from featherstar.robot.wrench import layer_matrix_from_vectors

#: The source's Figure 9 (e)-(h) weight sets [k_T, k_roll, k_pitch] (its caption; the labels are
#: garbled there, the order of k is its option-2 sentence's). Its starting configurations are not given.
SOURCE_FIG9_WEIGHTS = {"(e)": (0.0, 0.0, 1.0), "(f)": (0.0, 0.1, -1.0), "(g)": (0.0, -0.1, 1.0), "(h)": (0.0, 1.0, 0.0)}


def parse_weights(text) -> tuple[float, float, float]:
    """``"1,-1,-1"`` (or a sequence) -> (k_T, k_roll, k_pitch); refuses anything but three numbers."""
    parts = text.split(",") if isinstance(text, str) else list(text)
    try:
        vals = tuple(float(p) for p in parts)
    except (TypeError, ValueError):
        vals = ()
    if len(vals) != 3 or not all(np.isfinite(vals)):
        raise ValueError(f"weights must be three finite numbers KT,KROLL,KPITCH, got {text!r}")
    return vals


def thrust_objective(robot: Robot, attached, weights, signed: bool = False, layer_thrusts=None) -> np.ndarray:
    """Eq. 8 objective (k,) for configurations (k, n_slots) 0/1 [N]."""
    k_t, k_roll, k_pitch = parse_weights(weights)
    thrusts = robot.layer_thrusts if layer_thrusts is None else np.asarray(layer_thrusts, dtype=float)
    w = layer_matrix_from_vectors(robot, np.asarray(attached, dtype=float)) @ thrusts   # (k, 6)
    roll, pitch = w[..., 3] / robot.reference_arm, w[..., 4] / robot.reference_arm
    if not signed:
        roll, pitch = np.abs(roll), np.abs(pitch)
    return k_t * w[..., 2] + k_roll * roll + k_pitch * pitch


def _summary(robot, attached, weights, signed, thrusts) -> dict:
    w = layer_matrix_from_vectors(robot, np.asarray(attached, dtype=float)) @ thrusts
    return {"objective": float(thrust_objective(robot, attached[None], weights, signed, thrusts)[0]),
            "T_tot": float(w[2]), "tau_pitch": float(w[4]), "tau_roll": float(w[3])}


def detach_for_thrust(config: Configuration, weights, signed: bool = False, max_shed: int | None = None,
                      layer_thrusts=None, method: str = "auto", width: int = 32) -> DetachmentResult:
    """Choose feathers to shed from ``config`` for eq. 8 (see module docstring)."""
    robot = config.robot
    weights = parse_weights(weights)
    max_shed = check_max_shed(max_shed, config.n_attached)
    thrusts = robot.layer_thrusts if layer_thrusts is None else np.asarray(layer_thrusts, dtype=float)
    if thrusts.shape != (robot.n_layers,) or not np.all(np.isfinite(thrusts)) or np.any(thrusts < 0):
        raise ValueError(f"need {robot.n_layers} finite layer thrusts >= 0 N, got {np.ravel(thrusts).tolist()!r}")
    scale = 1.0 + float(np.sum(np.abs(weights))) * float(thrusts.sum()) * robot.n_slots

    def scorer(batch: np.ndarray) -> np.ndarray:
        per_layer = layer_matrix_from_vectors(robot, batch.astype(float)) * thrusts      # (k, 6, n_layers)
        imbalance = np.abs(per_layer[:, 3:5, :]).sum(axis=(1, 2)) / robot.reference_arm
        return np.stack([thrust_objective(robot, batch, weights, signed, thrusts), -imbalance], axis=1)

    res = search(np.asarray(config.attached), scorer, [1e-10 * scale, 1e-10 * scale], max_shed, method, width)
    after = Configuration(robot, tuple(res.attached))
    a0 = np.asarray(config.attached, dtype=bool)
    return DetachmentResult(
        before=config, after=after, shed=after.detached_from(config), objective="thrust",
        value_before=_summary(robot, a0, weights, signed, thrusts),
        value_after=_summary(robot, np.asarray(res.attached), weights, signed, thrusts),
        method=res.method, n_evaluated=res.n_evaluated,
        settings={"weights": {"k_T": weights[0], "k_roll": weights[1], "k_pitch": weights[2]},
                  "reading": "signed" if signed else "magnitude", "max_shed": max_shed,
                  "layer_thrusts_N": thrusts.tolist(), "reference_arm_m": robot.reference_arm})
