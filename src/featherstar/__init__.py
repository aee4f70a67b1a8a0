"""featherstar: simulate, design, control and drive a feather-star swimming robot.

Sub-packages by physical concept:

- ``featherstar.stroke``    the root-angle profile of a flapping stroke (and the servo model)
- ``featherstar.feather``   one flexible feather in water: parameters, dynamics, thrust
- ``featherstar.hydro``     drag-coefficient models and fluid media
- ``featherstar.sweep``     design studies over feathers and strokes, resumable and distributed
- ``featherstar.robot``     the robot body, configurations, wrench, controllability, detachment
- ``featherstar.swim``      6-DOF swimming simulation with detachment events
- ``featherstar.device``    serial protocol, host driver and device twin for the Arduino firmware
- ``featherstar.rig``       the thrust rig

All quantities are SI (m, kg, s, N, rad) inside the library; units appear in names only at the
edges (command line, files, wire protocol), e.g. ``width_mm``.
"""

__version__ = "0.1.0"

from featherstar.numba_cache import ensure_cache_dir as _ensure_cache_dir  # noqa: E402  (before numba loads)

_ensure_cache_dir()
