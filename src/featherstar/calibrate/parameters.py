"""What a fit can determine: each parameter with its model-file key, bounds, the coarse scan's
values and its default (the handbook or textbook value).

The bounds, scans and defaults are the quantities' own (``featherstar.design.quantities``, with
their reasons there): E 0.3-5 GPa, drag and added-mass multipliers 0.2-5 and 0.2-3, Kelvin-Voigt
damping times 0-0.5 s.
"""

from __future__ import annotations

import dataclasses

from featherstar.design.quantities import QUANTITIES
from featherstar.model.schema import FEATHER_KEYS


@dataclasses.dataclass(frozen=True)
class FitParameter:
    """A fittable parameter: ``name`` is its model-file key (edge unit), ``low``/``high`` the
    bounds, ``scan`` the coarse scan's values, ``default`` the uncalibrated value, ``scale``
    a typical size (for steps and the Jacobian's conditioning)."""

    name: str
    low: float
    high: float
    scan: tuple[float, ...]
    default: float
    scale: float

    @property
    def si(self) -> float:
        return FEATHER_KEYS[self.name].to_si

    @property
    def field(self) -> str:
        return FEATHER_KEYS[self.name].field


#: Every quantity with fit bounds (``featherstar.design.quantities``), in the table's order.
FIT_PARAMETERS: dict[str, FitParameter] = {
    q.name: FitParameter(q.name, q.fit.low, q.fit.high, q.fit.scan, q.default, q.fit.scale)
    for q in QUANTITIES.values() if q.fit is not None
}

#: Short names accepted by ``--fit``.
ALIASES = {"modulus": "modulus_gpa", "E": "modulus_gpa", "drag": "drag_scale", "added_mass": "added_mass_coefficient",
           "damping": "damping_time_s"}


def parse_names(text: str, known, aliases: dict[str, str]) -> tuple[str, ...]:
    """``--fit a,b`` -> the names (aliases resolved), each once; ValueError naming an unknown one."""
    names: list[str] = []
    for raw in str(text).split(","):
        raw = raw.strip()
        name = aliases.get(raw, raw)
        if name not in known:
            raise ValueError(f"--fit: unknown parameter {raw!r}; known: {', '.join(known)} "
                             f"(or {', '.join(aliases)})")
        if name in names:
            raise ValueError(f"--fit: {name} given twice")
        names.append(name)
    if not names:
        raise ValueError("--fit needs at least one parameter")
    return tuple(names)


def parse_fit(text: str) -> tuple[str, ...]:
    """``--fit modulus,drag_scale`` -> ("modulus_gpa", "drag_scale"); ValueError naming an unknown one."""
    return parse_names(text, FIT_PARAMETERS, ALIASES)
