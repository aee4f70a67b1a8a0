"""The keys of a model file, with their units, SI targets and physically plausible ranges.

Each ``[feather]`` key is a quantity of ``featherstar.design.quantities`` (its unit, factor to SI,
field and plausible range are defined there, once). Ranges are wide on purpose (they refuse values
that cannot be right, e.g. a modulus in Pa written where GPa is expected, not values that are
merely unusual).
"""

from __future__ import annotations

import dataclasses

from featherstar.design.quantities import MODEL_FILE_KEYS, QUANTITIES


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


#: The ``[feather]`` keys, from the one table of quantities (``featherstar.design.quantities``): each
#: key's unit, SI field and plausible range are that quantity's.
FEATHER_KEYS: dict[str, Key] = {
    name: Key(name, str(q.field), q.to_si, *q.plausible_range, q.label)
    for name, q in ((n, QUANTITIES[n]) for n in MODEL_FILE_KEYS)
}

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
