"""What ``calibrate swim`` can fit and the choices of its flags, in a module that imports nothing
heavy: ``featherstar calibrate swim --help`` lists them without numpy (issue 14). ``swim_fit``
(the fit: why these scales and bounds) and ``swim_data`` (the loading) import them from here."""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass(frozen=True)
class SwimParameter:
    """A fittable scale on body vectors: ``keys`` the BodyParams fields, ``indices`` their
    components (0-2 linear x, y, z; 3-5 angular), ``low``/``high`` bounds, ``scan`` the coarse
    scan's values, ``default`` 1 (the body values as they are)."""

    name: str
    keys: tuple[str, ...]
    indices: tuple[int, ...]
    low: float
    high: float
    scan: tuple[float, ...]
    default: float = 1.0
    scale: float = 1.0


SWIM_PARAMETERS: dict[str, SwimParameter] = {p.name: p for p in (
    SwimParameter("axial_drag", ("linear_damping", "quadratic_damping"), (2,), 0.05, 20.0, (0.3, 1.0, 3.0, 9.0)),
    SwimParameter("lateral_drag", ("linear_damping", "quadratic_damping"), (0, 1), 0.05, 20.0, (0.3, 1.0, 3.0)),
    SwimParameter("rotational_drag", ("linear_damping", "quadratic_damping"), (3, 4, 5), 0.05, 20.0,
                  (0.3, 1.0, 3.0)),
    SwimParameter("axial_added_mass", ("added_mass",), (2,), 0.05, 20.0, (0.3, 1.0, 3.0)),
    SwimParameter("lateral_added_mass", ("added_mass",), (0, 1), 0.05, 20.0, (0.3, 1.0, 3.0)),
    SwimParameter("rotational_added_mass", ("added_mass",), (3, 4, 5), 0.05, 20.0, (0.3, 1.0, 3.0)),
)}
#: Short names accepted by ``--fit``.
ALIASES = {"drag": "axial_drag", "surge_drag": "axial_drag", "added_mass": "axial_added_mass",
           "surge_added_mass": "axial_added_mass"}
TIME_ORIGINS = ("fit", "known")
ALIGNS = ("translation", "rotation")

#: Planes of a two-coordinate track: which world axes its (x, y) are.
PLANES = {"xy": (0, 1), "xz": (0, 2)}
