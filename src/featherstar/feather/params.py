"""Parameters of one feather: a rectangular polypropylene strip clamped at its root."""

from __future__ import annotations

import dataclasses

from featherstar import constants
from featherstar.errors import require_int_at_least, require_nonnegative, require_positive

#: The chain's elements unless told otherwise: the source's 10.
DEFAULT_ELEMENTS = 10


@dataclasses.dataclass(frozen=True)
class FeatherParams:
    """Geometry, material and discretisation of a feather.

    Attributes:
        width: w [m], > 0.
        length: l [m], > 0.
        thickness: t [m], > 0 (0.4 mm sheet in the source).
        youngs_modulus: E [Pa], > 0 (handbook range 1.1-1.55 GPa; default 1.3 GPa).
        density: rho_s [kg/m^3], > 0 (polypropylene about 905).
        elements: N rigid elements of the chain, >= 2 (10 in the source).
        damping_time: Kelvin-Voigt structural damping, each spring gets a parallel damper of
            ``damping_time * k`` [s]; 0 (the default, as in the source) is none.
        added_mass_coefficient: multiplier on the strip-theory added mass (dimensionless, >= 0;
            1, the default, is strip theory). A calibration parameter (``featherstar.model``).
        drag_scale: multiplier on both drag coefficients C_n and C_t of the drag model
            (dimensionless, >= 0; 1, the default, is the model as given). A calibration parameter.
    """

    width: float
    length: float
    thickness: float = constants.FEATHER_THICKNESS
    youngs_modulus: float = constants.POLYPROPYLENE_YOUNGS_MODULUS
    density: float = constants.POLYPROPYLENE_DENSITY
    elements: int = DEFAULT_ELEMENTS
    damping_time: float = 0.0
    added_mass_coefficient: float = 1.0
    drag_scale: float = 1.0

    def __post_init__(self) -> None:
        require_positive("feather width", self.width, "m")
        require_positive("feather length", self.length, "m")
        require_positive("feather thickness", self.thickness, "m")
        require_positive("Young's modulus", self.youngs_modulus, "Pa")
        require_positive("feather density", self.density, "kg/m^3")
        require_int_at_least("number of elements", self.elements, 2)
        require_nonnegative("structural damping time", self.damping_time, "s")
        require_nonnegative("added-mass coefficient", self.added_mass_coefficient)
        require_nonnegative("drag scale", self.drag_scale)
        object.__setattr__(self, "elements", int(self.elements))

    @classmethod
    def from_mm(cls, width_mm: float, length_mm: float, thickness_mm: float = constants.FEATHER_THICKNESS * 1e3,
                **kwargs) -> "FeatherParams":
        """Build from sizes in millimetres (other fields SI)."""
        for name, v in (("width", width_mm), ("length", length_mm), ("thickness", thickness_mm)):
            require_positive(f"feather {name}", v, "mm")
        return cls(width=width_mm * 1e-3, length=length_mm * 1e-3, thickness=thickness_mm * 1e-3, **kwargs)

    @property
    def second_moment(self) -> float:
        """I = w t^3 / 12 [m^4]."""
        return self.width * self.thickness**3 / 12.0

    @property
    def bending_stiffness(self) -> float:
        """EI [N m^2]."""
        return self.youngs_modulus * self.second_moment

    @property
    def mass_per_length(self) -> float:
        """mu = rho_s w t [kg/m]."""
        return self.density * self.width * self.thickness

    @property
    def element_length(self) -> float:
        """l_e = l / N [m]."""
        return self.length / self.elements

    @property
    def mass(self) -> float:
        """Mass of the plastic [kg]."""
        return self.mass_per_length * self.length
