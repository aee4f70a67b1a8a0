"""The parameters of a design in the units a user writes them (the edge), and their conversion to SI.

Every parameter has an edge name that carries its unit (``width_mm``, ``rise_s``,
``amplitude_deg``, ``modulus_gpa``), the SI field it sets (``FeatherParams.width``,
``Stroke.rise``, ...), one factor from the edge unit to SI, a default (edge units) and a check that
refuses bad values with a message naming the key and the value, and outside the quantity's physical
range (``featherstar.design.quantities``, with its reason; unit, factor and default come from there
too). ``feather_and_stroke`` is the one edge -> SI conversion of a design and ``edge_values`` the
one SI -> edge conversion. Bare names (``width``, ``rise``, ...) are accepted in config files as
aliases of the edge names, in the same units.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from featherstar.design.presets import FeatherDesign
from featherstar.design.quantities import QUANTITIES, RANGES
from featherstar.feather import FeatherParams
from featherstar.stroke import Stroke

#: How a parameter's values are checked: "positive" (> 0), "nonnegative" (>= 0),
#: "amplitude" (0 < deg <= 90), "elements" (integer >= 2), "name" (a drag-model name).
CHECKS = ("positive", "nonnegative", "amplitude", "elements", "name")
#: Which object a parameter's SI value goes into.
TARGETS = ("feather", "stroke", "options")


@dataclasses.dataclass(frozen=True)
class Parameter:
    """One design parameter.

    Attributes:
        name: edge name with its unit (the dataset coordinate), e.g. ``width_mm``.
        unit: the unit of the edge name ("mm", "s", "deg", "GPa", "" for counts and names).
        to_si: factor from the edge unit to SI (1 for counts and names).
        default: value (edge unit) used when a grid or search does not vary it (None: set by
            the sweep's options, e.g. ``elements`` and ``drag``).
        check: one of CHECKS.
        target: one of TARGETS (``FeatherParams``, ``Stroke`` or the simulation options).
        field: the SI attribute it sets on ``target`` (e.g. ``youngs_modulus``).
        description: a few words for help texts and plot labels.
    """

    name: str
    unit: str
    to_si: float
    default: Any
    check: str
    target: str
    field: str
    description: str

    @property
    def label(self) -> str:
        """Plot/axis label, e.g. ``width [mm]``."""
        return f"{self.description} [{self.unit}]" if self.unit else self.description

    def __post_init__(self) -> None:
        if self.check not in CHECKS or self.target not in TARGETS:
            raise ValueError(f"parameter {self.name}: check must be one of {CHECKS} and target one of {TARGETS}, "
                             f"got {self.check!r}, {self.target!r}")

    def si(self, value: Any) -> Any:
        """The SI value of an edge-unit ``value`` (int for counts, the name itself for names)."""
        if self.check == "name":
            return value
        if self.check == "elements":
            return int(value)
        return float(value) * self.to_si

    def edge(self, value: float) -> float:
        """The edge-unit value of an SI ``value``."""
        return float(value) / self.to_si

    def validate(self, value: Any, where: str) -> Any:
        """Return the checked value (float, int or str); raise ValueError naming ``where`` and it."""
        if self.check == "name":
            if not isinstance(value, str) or not value:
                raise ValueError(f"{where}: {self.name} values must be drag-model names (strings), got {value!r}")
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ValueError(f"{where}: {self.name} must be a finite number, got {value!r}")
        if self.check == "elements":
            if not float(value).is_integer() or value < 2:
                raise ValueError(f"{where}: {self.name} must be an integer >= 2, got {value!r}")
            return self.in_range(int(value), where)
        v = float(value)
        if self.check == "positive" and v <= 0:
            raise ValueError(f"{where}: {self.name} must be > 0 {self.unit}, got {value!r}")
        if self.check == "nonnegative" and v < 0:
            raise ValueError(f"{where}: {self.name} must be >= 0 {self.unit}, got {value!r}")
        if self.check == "amplitude" and not 0 < v <= 90:
            raise ValueError(f"{where}: {self.name} must be in (0, 90] deg, got {value!r}")
        return self.in_range(v, where)

    def in_range(self, value: Any, where: str) -> Any:
        """``value`` checked against the parameter's physical range (``design.quantities``), if it has one."""
        rng = RANGES.get(self.name)
        return value if rng is None else rng.check(value, where)


#: Every design parameter, in the order dataset dimensions are laid out (geometry first, then
#: the controller, then the model), with how its values are checked. Unit, factor to SI, default
#: (the source's p*, its material and the mechanism's full amplitude), target, field and
#: description are the quantity's (``featherstar.design.quantities``); ``drag`` names a drag model.
_CHECKED = (("width_mm", "positive"), ("length_mm", "positive"), ("thickness_mm", "positive"),
            ("modulus_gpa", "positive"), ("elements", "elements"), ("rise_s", "positive"), ("fall_s", "positive"),
            ("hold_s", "nonnegative"), ("amplitude_deg", "amplitude"))


def _parameter(name: str, check: str) -> Parameter:
    q = QUANTITIES[name]
    return Parameter(name, q.unit, q.to_si, q.default, check, str(q.target), str(q.field), q.description)


PARAMETERS: dict[str, Parameter] = {
    **{name: _parameter(name, check) for name, check in _CHECKED},
    "drag": Parameter("drag", "", 1.0, None, "name", "options", "drag", "drag model"),
}

#: Bare names accepted in config files, in the edge units above.
ALIASES = {
    "width": "width_mm", "length": "length_mm", "thickness": "thickness_mm", "modulus": "modulus_gpa",
    "youngs_modulus_gpa": "modulus_gpa", "rise": "rise_s", "fall": "fall_s", "hold": "hold_s",
    "amplitude": "amplitude_deg",
}

#: Parameters of a controller (the stroke); the others make up a geometry (and its model).
CONTROLLER = tuple(name for name, p in PARAMETERS.items() if p.target == "stroke")
#: Edge name of each SI field.
EDGE_NAMES = {p.field: name for name, p in PARAMETERS.items()}


def canonical_name(key: str, where: str) -> str:
    """The edge name for a config key (alias or edge name); ValueError for unknown keys."""
    name = ALIASES.get(key, key)
    if name not in PARAMETERS:
        raise ValueError(
            f"{where}: unknown parameter {key!r}; known: {', '.join(PARAMETERS)} "
            f"(or {', '.join(ALIASES)})"
        )
    return name


def feather_and_stroke(values: dict[str, Any], shape: str = "cosine") -> tuple[FeatherParams, Stroke]:
    """The simulator's (FeatherParams, Stroke) of one design given by edge-unit ``values``.

    ``values`` needs every feather and stroke parameter of PARAMETERS; ``shape`` is the ramp shape.
    """
    si = {target: {p.field: p.si(values[name]) for name, p in PARAMETERS.items() if p.target == target}
          for target in ("feather", "stroke")}
    return FeatherParams(**si["feather"]), Stroke(**si["stroke"], shape=shape)


def edge_values(design: FeatherDesign) -> dict[str, float]:
    """The edge-unit values of a design's fields, e.g. p* -> {"width_mm": 40.0, ..., "hold_s": 0.0}."""
    return {EDGE_NAMES[f.name]: PARAMETERS[EDGE_NAMES[f.name]].edge(getattr(design, f.name))
            for f in dataclasses.fields(design)}
