"""The keys of a model file, with their units, SI targets and physically plausible ranges.

Ranges are wide on purpose (they refuse values that cannot be right, e.g. a modulus in Pa
written where GPa is expected, not values that are merely unusual): polymers' tensile moduli
lie within 0.01-100 GPa, solid densities 100-20,000 kg/m^3; the added-mass and drag
multipliers are factors on textbook models, where 0-5 and 0-10 already allow gross departures.
"""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass(frozen=True)
class Key:
    """One scalar of the ``[feather]`` table.

    Attributes:
        name: the key with its unit (``modulus_gpa``).
        field: the FeatherParams field it sets.
        to_si: factor from the key's unit to SI.
        low, high: inclusive plausible range in the key's unit.
        description: a few words for messages and plot labels.
    """

    name: str
    field: str
    to_si: float
    low: float
    high: float
    description: str


FEATHER_KEYS: dict[str, Key] = {k.name: k for k in (
    Key("modulus_gpa", "youngs_modulus", 1e9, 0.01, 100.0, "Young's modulus [GPa]"),
    Key("density_kg_m3", "density", 1.0, 100.0, 20000.0, "density [kg/m^3]"),
    Key("thickness_mm", "thickness", 1e-3, 0.01, 10.0, "thickness [mm]"),
    Key("added_mass_coefficient", "added_mass_coefficient", 1.0, 0.0, 5.0, "added-mass coefficient"),
    Key("drag_scale", "drag_scale", 1.0, 0.0, 10.0, "drag scale"),
    Key("damping_time_s", "damping_time", 1.0, 0.0, 1.0, "structural damping time [s]"),
)}

#: ``[body]`` vectors: 6 values (surge, sway, heave [SI linear], roll, pitch, yaw [SI angular]), >= 0,
#: each the BodyParams field of the same name.
BODY_KEYS = ("added_mass", "linear_damping", "quadratic_damping")
#: Largest plausible body value (a 20 kg robot's added mass or damping is orders below this).
BODY_HIGH = 1e4

#: ``[drag]`` models: flat_plate (featherstar.hydro.FlatPlateDrag), constant {cn, ct}, table
#: {csv = FILE} or inline {re or velocity_m_s, cn, ct} lists.
DRAG_MODELS = ("flat_plate", "constant", "table")

#: Top-level tables a model file may hold.
TABLES = ("schema", "feather", "drag", "body", "posterior", "fit")
SCHEMA = "featherstar-model-1"
