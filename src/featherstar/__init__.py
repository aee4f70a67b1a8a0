"""featherstar: simulate, design, control and drive a feather-star swimming robot.

Sub-packages by physical concept (README "Layout" gives their floors):

- ``featherstar.stroke``    the root-angle profile of a flapping stroke (and the servo model)
- ``featherstar.hydro``     drag-coefficient models and fluid media
- ``featherstar.feather``   one flexible feather in water: parameters, dynamics, thrust
- ``featherstar.design``    named designs (p*), the parameter table with units and ranges, design keys
- ``featherstar.model``     model files: calibrated physical parameters with their provenance
- ``featherstar.robot``     the robot body, configurations, wrench, rigid-body models
- ``featherstar.controllability``, ``featherstar.detachment``  Gramians; which feathers to shed
- ``featherstar.swim``      6-DOF swimming simulation with detachment events
- ``featherstar.sweep``, ``featherstar.optimize``  design studies, resumable and distributed
- ``featherstar.device``    serial protocol, host driver, device twin and flashing for the firmware
- ``featherstar.rig``       the thrust rig
- ``featherstar.track``     measuring swims and feathers from video
- ``featherstar.calibrate`` fitting the models to measurements; the source's findings
- ``featherstar.console``   the operator's web console and missions
- ``featherstar.report``    the reproduction report (``featherstar reproduce``)

All quantities are SI (m, kg, s, N, rad) inside the library; units appear in names only at the
edges (command line, files, wire protocol), e.g. ``width_mm``.
"""

__version__ = "0.1.0"

from featherstar.numba_cache import drop_stale_kernels as _drop_stale_kernels  # noqa: E402  (before numba loads)
from featherstar.numba_cache import ensure_cache_dir as _ensure_cache_dir  # noqa: E402

_ensure_cache_dir()
_drop_stale_kernels()
