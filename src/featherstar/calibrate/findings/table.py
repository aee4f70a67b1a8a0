"""The source's findings as data (``findings.toml``, shipped in the package) and their predicates.

A finding has an ``id``, its ``text``, the ``source`` section it cites and a predicate ``kind``
over simulated results: ``results[quantity][(width_mm, length_mm, controller)]`` (controller
1-based; quantity ``thrust`` [N] or ``rod_speed`` [m/s]). ``evaluate`` answers True or False,
or None when the results lack a design the predicate needs (not evaluated, never guessed).
"""

from __future__ import annotations

import dataclasses
from importlib import resources
from typing import Any

KINDS = ("best_design", "controller_order", "controller_poor", "best_in_region", "speed_ratio")
QUANTITIES = ("thrust", "rod_speed")
SCHEMA = "featherstar-findings-1"

Results = dict[str, dict[tuple[float, float, int], float]]


@dataclasses.dataclass(frozen=True)
class Finding:
    """One finding: ``id``, ``text``, ``source`` (the source's section), ``kind``, ``quantity`` and
    the predicate's parameters ``params`` (as in findings.toml)."""

    id: str
    text: str
    source: str
    kind: str
    quantity: str
    params: dict[str, Any]

    def needs(self) -> list[tuple[float, float, int]]:
        """The (width_mm, length_mm, controller) designs the predicate reads."""
        p = self.params
        if self.kind == "best_design":
            return [(w, l, p["controller"]) for w, l in p["designs"]]
        if self.kind in ("controller_order", "controller_poor", "best_in_region"):
            return [(w, l, c) for w, l in p["designs"] for c in p["controllers"]]
        return [tuple(d) for d in p["numerator"] + p["denominator"]]

    def evaluate(self, results: Results) -> bool | None:
        """Whether the finding holds in ``results`` (None: a needed design is missing)."""
        table = results.get(self.quantity, {})
        key = {(float(w), float(l), int(c)): v for (w, l, c), v in table.items()}
        if any((float(w), float(l), int(c)) not in key for w, l, c in self.needs()):
            return None
        p = self.params

        def at(w, l, c):
            return key[(float(w), float(l), int(c))]

        if self.kind == "best_design":
            best = max(p["designs"], key=lambda d: at(d[0], d[1], p["controller"]))
            return [float(x) for x in best] == [float(x) for x in p["expect"]]
        if self.kind == "controller_order":
            mean = {c: sum(at(w, l, c) for w, l in p["designs"]) / len(p["designs"]) for c in p["controllers"]}
            ranked = sorted(mean, key=lambda c: mean[c], reverse=True)
            return ranked[:len(p["order"])] == list(p["order"])
        if self.kind == "controller_poor":
            return all(at(w, l, p["controller"]) < p["fraction"] * max(at(w, l, c) for c in p["controllers"])
                       for w, l in p["designs"])
        if self.kind == "best_in_region":
            w, l = max(p["designs"], key=lambda d: max(at(d[0], d[1], c) for c in p["controllers"]))
            return p["width_mm"][0] <= w <= p["width_mm"][1] and p["length_mm"][0] <= l <= p["length_mm"][1]
        # speed_ratio: every numerator design over its denominator design, within [at_least, at_most]
        ratios = [at(*a) / at(*b) if at(*b) > 0 else float("inf") for a, b in zip(p["numerator"], p["denominator"])]
        return all(r >= p.get("at_least", float("-inf")) and r <= p.get("at_most", float("inf")) for r in ratios)


_NEEDED = {"best_design": ("designs", "controller", "expect"),
           "controller_order": ("designs", "controllers", "order"),
           "controller_poor": ("designs", "controllers", "controller", "fraction"),
           "best_in_region": ("designs", "controllers", "width_mm", "length_mm"),
           "speed_ratio": ("numerator", "denominator")}


def finding_from_dict(raw: dict, where: str = "findings file") -> Finding:
    """A checked Finding (ValueError naming the finding and the key)."""
    name = raw.get("id", "?")
    for k in ("id", "text", "source", "kind", "quantity"):
        if not isinstance(raw.get(k), str) or not raw[k]:
            raise ValueError(f"{where}: finding {name!r} needs a text {k}, got {raw.get(k)!r}")
    if raw["kind"] not in KINDS:
        raise ValueError(f"{where}: finding {name!r} kind must be one of {', '.join(KINDS)}, got {raw['kind']!r}")
    if raw["quantity"] not in QUANTITIES:
        raise ValueError(f"{where}: finding {name!r} quantity must be one of {', '.join(QUANTITIES)}, "
                         f"got {raw['quantity']!r}")
    params = {k: v for k, v in raw.items() if k not in ("id", "text", "source", "kind", "quantity")}
    missing = [k for k in _NEEDED[raw["kind"]] if k not in params]
    if missing:
        raise ValueError(f"{where}: finding {name!r} ({raw['kind']}) lacks {', '.join(missing)}")
    if raw["kind"] == "speed_ratio" and len(params["numerator"]) != len(params["denominator"]):
        raise ValueError(f"{where}: finding {name!r} needs as many numerator as denominator designs")
    return Finding(raw["id"], raw["text"], raw["source"], raw["kind"], raw["quantity"], params)


def load_findings(text: str | None = None) -> list[Finding]:
    """The findings of ``text`` (TOML), by default the package's findings.toml."""
    import tomllib

    if text is None:
        text = resources.files("featherstar.calibrate.findings").joinpath("findings.toml").read_text(encoding="utf-8")
    doc = tomllib.loads(text)
    if doc.get("schema") != SCHEMA:
        raise ValueError(f"findings file: schema must be {SCHEMA!r}, got {doc.get('schema')!r}")
    findings = [finding_from_dict(f) for f in doc.get("finding", [])]
    ids = [f.id for f in findings]
    if len(set(ids)) != len(ids):
        raise ValueError(f"findings file: an id is repeated in {ids}")
    return findings
