"""A batch's per-design figures of merit, from the kernel's raw arrays, without a Dataset.

What ``simulate`` reports per design (mean thrust, drift, peak force ...) is computed here once,
from stacked arrays, and used twice: by ``simulate``'s Dataset and by callers that need only the
figures (a sweep's store rows: ``featherstar.sweep.execute``), which then skip building a Dataset
of every sample.
"""

from __future__ import annotations

import numpy as np

from featherstar.feather import layout
from featherstar.feather.periodic import DRIFT_TOLERANCE, remaining_drift


def last_cycle_figures(samples: np.ndarray, cycle_thrust: np.ndarray, cycle_power: np.ndarray,
                       static_fz: np.ndarray, samples_per_cycle: int) -> dict[str, np.ndarray]:
    """Per-design figures (designs,) of a batch.

    Args:
        samples: (designs, cycles * samples_per_cycle, N_OUT) output samples (``layout.OUT_*``).
        cycle_thrust, cycle_power: (designs, cycles) period means [N], [W].
        static_fz: (designs,) root force along z of the feather at rest [N] (minus its net weight).
        samples_per_cycle: samples per period.

    Returns:
        mean_thrust [N] and mean_servo_power [W] of the last cycle; remaining_drift [1] and
        periodic (drift <= DRIFT_TOLERANCE); peak_force [N], the largest dynamic root force
        |F - F_static| of the last cycle; peak_thrust [N]; peak_torque [N m], the largest |torque|
        of the last cycle; peak_angle [rad], the largest root angle of the last cycle.
    """
    last = samples[:, -samples_per_cycle:]
    dyn = last[:, :, layout.OUT_FX] ** 2 + (last[:, :, layout.OUT_FZ] - static_fz[:, None]) ** 2
    drift = remaining_drift(cycle_thrust)
    return dict(
        mean_thrust=cycle_thrust[:, -1], mean_servo_power=cycle_power[:, -1], remaining_drift=drift,
        periodic=drift <= DRIFT_TOLERANCE, peak_force=np.sqrt(dyn.max(axis=1)),
        peak_thrust=last[:, :, layout.OUT_THRUST].max(axis=1),
        peak_torque=np.abs(last[:, :, layout.OUT_TORQUE]).max(axis=1),
        peak_angle=last[:, :, layout.OUT_ANGLE].max(axis=1),
    )
