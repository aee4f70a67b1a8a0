"""What a findings search (``findings_search.search``) says: per finding where it holds, which
findings hold together, the parameter set satisfying most, and what was seen where a finding fails.

``summarize`` returns a JSON-able dict (``calibrate findings --json``, ``findings.json``):

- ``findings``: per finding ``id, text, source, evaluated`` (False: the search has no result it
  needs, e.g. the rod-speed findings with ``rod="none"``), ``evaluated_at_points`` (count),
  ``holds_with_defaults``, ``holds_with_best``, ``holds_at_points`` (count), ``holds_at`` (the
  parameter sets), ``values_where_holds``
  {parameter: the grid values at which it holds at some point}, ``seen_at_defaults`` and
  ``seen`` (what the predicate saw: the winning design, the controllers' order, the poor
  controller's worst fraction; over the grid, how often each answer came);
- ``together``: the maximal sets of findings that hold at one point (no larger set containing
  them does), each with its number of points and an example;
- ``best``: the point where most findings hold (ties: the fewest parameters off their defaults,
  then the smallest summed relative distance to them), with the findings holding and failing;
- ``all_hold_together``: whether one point satisfies every evaluated finding; ``verdict``: a
  sentence per finding that holds nowhere, saying what the search saw instead;
- ``rod``: how the rod-speed findings were evaluated (mode, points, duration, runs swum, reused,
  not settled).
"""

from __future__ import annotations

import collections
from typing import Any

from featherstar.calibrate.findings.table import Finding
from featherstar.calibrate.findings.search import DEFAULTS, ROD_DURATION_S, Point, Search


def _design(d) -> str:
    return f"{float(d[0]):g} x {float(d[1]):g} mm"


def observe(finding: Finding, point: Point) -> str | None:
    """What the predicate of ``finding`` saw at ``point`` (None where it is not evaluated)."""
    if point.holds.get(finding.id) is None:
        return None
    table = {(float(w), float(l), int(c)): v for (w, l, c), v in point.results[finding.quantity].items()}
    p = finding.params

    def at(w, l, c):
        return table[(float(w), float(l), int(c))]

    if finding.kind == "best_design":
        return "best " + _design(max(p["designs"], key=lambda d: at(d[0], d[1], p["controller"])))
    if finding.kind == "best_in_region":
        return "best " + _design(max(p["designs"], key=lambda d: max(at(d[0], d[1], c) for c in p["controllers"])))
    if finding.kind == "controller_order":
        mean = {c: sum(at(w, l, c) for w, l in p["designs"]) / len(p["designs"]) for c in p["controllers"]}
        return "order " + " > ".join(str(c) for c in sorted(mean, key=lambda c: mean[c], reverse=True))
    if finding.kind == "controller_poor":
        worst = max(at(w, l, p["controller"]) / max(at(w, l, c) for c in p["controllers"]) for w, l in p["designs"])
        return f"controller {p['controller']} at most {worst:.2f} of the best"
    ratios = [at(*a) / at(*b) for a, b in zip(p["numerator"], p["denominator"])]
    return "ratios " + ", ".join(f"{r:.2f}" for r in ratios)


def _distance(params: dict[str, float]) -> tuple[int, float]:
    off = [k for k, v in params.items() if v != DEFAULTS.get(k, v)]
    rel = sum(abs(params[k] - DEFAULTS[k]) / max(abs(DEFAULTS[k]), 1.0) for k in off)
    return len(off), rel


def summarize(findings: list[Finding], result: Search) -> dict[str, Any]:
    """The report of ``result`` for ``findings`` (see the module docstring)."""
    points = result.points
    defaults = next(p for p in points if p.params == {k: DEFAULTS.get(k, v[0]) for k, v in result.grid.items()})
    evaluated = [f for f in findings if any(p.holds.get(f.id) is not None for p in points)]
    ids = [f.id for f in evaluated]

    def holding(p: Point) -> frozenset[str]:
        return frozenset(i for i in ids if p.holds.get(i) is True)

    best = max(points, key=lambda p: (len(holding(p)), tuple(-x for x in _distance(p.params))))
    sets = collections.Counter(holding(p) for p in points)
    maximal = [s for s in sets if s and not any(s < t for t in sets)]
    together = [{"findings": sorted(s), "points": sets[s],
                 "example": next(p.params for p in points if holding(p) == s)}
                for s in sorted(maximal, key=lambda s: (-len(s), -sets[s], sorted(s)))]
    rows, verdict = [], []
    for f in findings:
        where = [p for p in points if p.holds.get(f.id) is True]
        seen = collections.Counter(observe(f, p) for p in points if p.holds.get(f.id) is not None)
        row: dict[str, Any] = {"id": f.id, "text": f.text, "source": f.source, "evaluated": f in evaluated,
               "evaluated_at_points": sum(p.holds.get(f.id) is not None for p in points),
               "holds_with_defaults": defaults.holds.get(f.id), "holds_with_best": best.holds.get(f.id),
               "holds_at_points": len(where), "holds_at": [p.params for p in where],
               "values_where_holds": {k: sorted({p.params[k] for p in where}) for k in result.grid},
               "seen_at_defaults": observe(f, defaults),
               "seen": [{"seen": s, "points": n} for s, n in seen.most_common()]}
        rows.append(row)
        if f not in evaluated:
            verdict.append(f"{f.id}: not evaluated (this search computed no {f.quantity}"
                           + (f"; rod mode {result.rod_mode!r})" if f.quantity == "rod_speed" else ")"))
        elif not where:
            common = ", ".join(f"{s['seen']} at {s['points']}" for s in row["seen"][:3])
            verdict.append(f"{f.id}: holds at none of the {row['evaluated_at_points']} points evaluated; seen "
                           f"instead: {common}")
    all_together = bool(ids) and any(holding(p) == frozenset(ids) for p in points)
    if not all_together and ids:
        verdict.append(f"no point satisfies all {len(ids)} evaluated findings; the most at once: "
                       f"{len(holding(best))} ({', '.join(sorted(holding(best))) or 'none'})")
    return {
        "grid": {k: list(v) for k, v in result.grid.items()}, "defaults": dict(defaults.params),
        "cycles": result.cycles, "points": len(points), "simulated": result.simulated, "reused": result.reused,
        "findings": rows, "together": together, "all_hold_together": all_together,
        "best": {"params": dict(best.params), "holds": sorted(holding(best)),
                 "fails": sorted(i for i in ids if best.holds.get(i) is False), "count": len(holding(best)),
                 "of": len(ids)},
        "verdict": verdict,
        "rod": {"mode": result.rod_mode, "points": result.rod_points, "duration_s": ROD_DURATION_S,
                "swum": result.rod_swum, "reused": result.rod_reused, "not_settled": list(result.rod_unsettled)},
    }
