"""A sweep's row: what is kept of one simulated design, each column named once with its type and unit.

The store's table (``store``), the diverged row (``execute``) and the Dataset's variables with
their attributes (``dataset``) are all derived from RESULTS and PER_CYCLE. A row is stored under
its ``row_key``: the design's key (``featherstar.design.key``, the design and the model only)
combined with ROW_VERSION, the version of this reduction.
"""

from __future__ import annotations

import dataclasses
import hashlib

from featherstar.design.key import design_key
from featherstar.feather import FeatherParams, SimulationOptions
from featherstar.stroke import Stroke

#: Version of the reduction from a simulation to a row (``execute``: which values, how ``reach``
#: and ``peak_torque`` are computed). Part of every row's key beside the design's key: change it
#: whenever a stored value would come out differently, so that no row of the old reduction is
#: served as a new one.
ROW_VERSION = "sweep-row-1"
#: How each column's dtype is stored in SQLite.
SQL_TYPES = {"float64": "REAL", "bool": "INTEGER"}


@dataclasses.dataclass(frozen=True)
class Column:
    """One result of a design: a store column and a Dataset variable.

    Attributes:
        name: column and variable name.
        dtype: "float64" (NaN when the design diverged) or "bool" (False when it diverged).
        unit: unit of the value ("1" for ratios, "" for flags).
        long_name: what it is, for the Dataset's attributes.
    """

    name: str
    dtype: str
    unit: str
    long_name: str

    @property
    def sql(self) -> str:
        """The column's SQLite type."""
        return SQL_TYPES[self.dtype]

    @property
    def attrs(self) -> dict[str, str]:
        """The Dataset variable's attributes (``units`` when it has one, ``long_name``)."""
        return {"units": self.unit, "long_name": self.long_name} if self.unit else {"long_name": self.long_name}


#: The scalar results of a design, in table order.
RESULTS = (
    Column("mean_thrust", "float64", "N", "mean thrust of the last cycle"),
    Column("periodic", "bool", "", "last two cycle means within 1 %"),
    Column("peak_force", "float64", "N", "largest dynamic root force, last cycle"),
    Column("peak_thrust", "float64", "N", "largest thrust, last cycle"),
    Column("servo_power", "float64", "W", "mean servo power, last cycle"),
    Column("peak_torque", "float64", "N m", "largest root torque, last cycle"),
    Column("reach", "float64", "1", "largest root angle over commanded amplitude, last cycle"),
)
#: The per-cycle result, (cycles,) float64 [N]; stored as little-endian float64 bytes.
PER_CYCLE = Column("cycle_mean_thrust", "float64", "N", "mean thrust of each cycle")


def row_key(feather: FeatherParams, stroke: Stroke, options: SimulationOptions) -> str:
    """64 hex digits: the store key of a design's row, SHA-256 of ROW_VERSION and its design key."""
    return hashlib.sha256(f"{ROW_VERSION}|{design_key(feather, stroke, options)}".encode("utf-8")).hexdigest()
