"""A fit's outputs: its JSON summary and the model file it makes (values with provenance)."""

from __future__ import annotations

import datetime
import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from featherstar.calibrate.data import Measurement
from featherstar.calibrate.fit import FitResult


def _num(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def fit_summary(res: FitResult, measurements: Sequence[Measurement], model_file: str | None,
                posterior=None, discretisation=None) -> dict[str, Any]:
    """The ``--json`` object: fitted {name: value or null}, std (the Jacobian's, the data's standard
    errors taken as right), std_scaled (x sqrt(reduced chi-square) where that is above 1),
    correlation, residuals, cost, warnings, ...; with ``posterior`` (a PosteriorResult) its
    ``posterior`` object; with ``discretisation`` (a DiscretisationCheck) its ``discretisation``
    object and ``std_total``."""
    n = len(res.names)
    out: dict[str, Any] = {
        "fitted": res.fitted(),
        "std": {k: _num(s) for k, s in zip(res.names, res.std)},
        "std_scaled": {k: _num(s) for k, s in zip(res.names, res.std_scaled)},
        "best_point": {k: float(v) for k, v in zip(res.names, res.best)},
        "identifiable": {k: bool(v) for k, v in zip(res.names, res.identifiable)},
        "unidentifiable": res.unidentifiable_reason or None,
        "correlation": [[_num(res.correlation[i, j]) for j in range(n)] for i in range(n)],
        "singular_values": [float(s) for s in res.singular_values],
        "residuals": [float(r) for r in res.residuals],
        "designs": [{"label": m.label, "source": m.source, "measured_N": float(m.thrust_N),
                     "sigma_N": float(m.sigma_N), "fitted_N": float(p), "ratio": _num(p / m.thrust_N)
                     if m.thrust_N else None} for m, p in zip(measurements, res.predicted)],
        "cost": res.cost,
        "reduced_chi_square": res.reduced_chi_square,
        "degrees_of_freedom": res.dof,
        "chi_square_p": res.chi_square_p,
        "elements": res.elements,
        "warnings": list(res.warnings),
        "converged": res.converged,
        "message": res.message,
        "not_converged": res.not_converged("--max-evaluations") or None,
        "max_evaluations": res.max_evaluations,
        "evaluations": res.evaluations,
        "simulations": res.simulations,
        "model_file": model_file,
    }
    if posterior is not None:
        out["posterior"] = posterior.summary()
    if discretisation is not None:
        out["discretisation"] = discretisation.summary()
        out["std_total"] = out["discretisation"]["std_total"]
        refit = discretisation.refined.not_converged("--max-evaluations")
        if refit:  # the shift, and std_total with it, come from a point that is no minimum
            out["converged"] = False
            out["not_converged"] = "; ".join(filter(None, [out["not_converged"], f"the refit at "
                                                           f"{discretisation.refined_elements} elements: {refit}"]))
    return out


def fitted_model(res: FitResult, data_paths: Sequence[str | Path], base=None, note: str = "", posterior=None,
                 discretisation=None):
    """The Model of ``base`` (or an empty one) with the identifiable fitted values, each with its
    std, the data files' SHA-256 and the time; plus a ``[fit]`` summary.

    Each value's std is the one to trust: ``std_scaled`` (equal to ``std`` unless the reduced
    chi-square is above 1), with a ``discretisation`` check ``std_total``; ``[fit]`` keeps the
    unscaled ``jacobian_std`` beside it, the reduced chi-square and the chain's ``elements``.

    With ``posterior`` (a PosteriorResult): its samples become the ``[posterior]`` table (names,
    samples), each value's std is the posterior's (the Jacobian's stays in ``[fit]``
    ``jacobian_std``), and ``[fit]`` ``posterior`` says how the samples were drawn."""
    import dataclasses

    from featherstar.model import DataRef, Model, Provenance

    when = datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0).isoformat()
    refs = tuple(DataRef.of(p) for p in data_paths)
    feather = dict(base.feather) if base is not None else {}
    trusted = res.std_scaled if discretisation is None else discretisation.std_total
    stds = trusted if posterior is None else np.where(res.identifiable, posterior.std, np.nan)
    if posterior is not None:
        note = (note + "; " if note else "") + f"std from the posterior ({len(posterior.samples)} samples)"
    for name, v, s, ok in zip(res.names, res.best, stds, res.identifiable):
        if ok:
            feather[name] = (float(v), Provenance("fitted", float(s) if math.isfinite(s) else None, refs, when, note))
    fit: dict[str, Any] = {
           "parameters": list(res.names), "cost": res.cost,
           "converged": res.converged and (discretisation is None or discretisation.refined.converged),
           "measurements": int(len(res.residuals)), "elements": int(res.elements),
           "reduced_chi_square": float(res.reduced_chi_square),
           "correlation": [[float(x) if math.isfinite(x) else 0.0 for x in row] for row in np.asarray(res.correlation)]}
    if res.unidentifiable_reason:
        fit["unidentifiable"] = res.unidentifiable_reason
    if res.warnings:
        fit["warnings"] = list(res.warnings)
    if discretisation is not None:
        fit["discretisation_shift"] = {n: float(v) for n, v in zip(res.names, discretisation.shift)}
    post: dict[str, Any] = {}
    if posterior is not None or not np.array_equal(trusted, res.std, equal_nan=True):
        fit["jacobian_std"] = {n: float(s) for n, s in zip(res.names, res.std) if math.isfinite(s)}
    if posterior is not None:
        summary = posterior.summary()
        per_name = ("mean", "std", "q2_5", "q97_5", "tau")
        table: dict[str, Any] = {k: v for k, v in summary.items()
                                 if v is not None and k != "warnings" and k not in per_name}
        for k in per_name:
            table[k] = {n: v for n, v in summary[k].items() if v is not None}
        fit["posterior"] = table
        post = {"posterior_names": tuple(posterior.names), "posterior": np.asarray(posterior.samples, float)}
    elif base is not None and set(base.posterior_names) & set(res.names):
        post = {"posterior_names": (), "posterior": None}  # the base's samples describe the values refitted here
    return dataclasses.replace(base, feather=feather, fit=fit, path=None, **post) if base is not None else \
        Model(feather=feather, fit=fit, **post)


def print_fitted(summary: dict[str, Any], names: Sequence[str], reason: str, unit: str = "") -> None:
    """The text report's lines of fitted values (``value +- std``, with the scaled std and the
    discretisation's total where they differ, or "not identifiable") and the reason."""
    for n in names:
        v, s = summary["fitted"][n], summary["std"][n]
        extra = []
        scaled = summary.get("std_scaled", {}).get(n)
        if scaled is not None and s is not None and scaled > s:
            extra.append(f"scaled {scaled:.2g}")
        total = summary.get("std_total", {}).get(n)
        if total is not None:
            extra.append(f"with discretisation {total:.2g}")
        tail = f" ({', '.join(extra)})" if extra else ""
        print(f"{n}: " + (f"{v:.5g} +- {s:.2g}{unit}{tail}" if v is not None else "not identifiable"))
    if reason:
        print(f"unidentifiable: {reason}")
