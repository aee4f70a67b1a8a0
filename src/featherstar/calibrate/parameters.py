"""What a fit can determine: each parameter with its model-file key, plausible bounds, the
coarse scan's values and its default (the handbook or textbook value).

Bounds are the plausible physical ranges of issue 9: E 0.3-5 GPa (polypropylene's handbook
1.1-1.55 GPa, the issue's search range 0.8-3 GPa, with room beyond for other sheets); drag and
added-mass multipliers 0.2-5 and 0.2-3 around the textbook models; Kelvin-Voigt damping times
0-0.5 s (plastics' loss factors of a few per cent give ~1e-3 s at the feather's 1 Hz).
The scan covers the range coarsely because thrust is not monotone in E (issue 9: p* gives 10.7
mN at 1.3 GPa and 5.4 at 1.6): a local fit from the default can land in the wrong basin.
"""

from __future__ import annotations

import dataclasses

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


FIT_PARAMETERS: dict[str, FitParameter] = {p.name: p for p in (
    FitParameter("modulus_gpa", 0.3, 5.0, (0.8, 1.0, 1.2, 1.45, 1.7, 2.0, 2.4, 3.0), 1.3, 1.0),
    FitParameter("drag_scale", 0.2, 5.0, (0.6, 1.0, 1.6), 1.0, 1.0),
    FitParameter("added_mass_coefficient", 0.2, 3.0, (0.6, 1.0, 1.4), 1.0, 1.0),
    FitParameter("damping_time_s", 0.0, 0.5, (0.0, 0.005, 0.02), 0.0, 0.01),
)}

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
