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
                posterior=None) -> dict[str, Any]:
    """The ``--json`` object: fitted {name: value or null}, std (the Jacobian's), correlation,
    residuals, cost, ...; with ``posterior`` (a PosteriorResult) its ``posterior`` object."""
    n = len(res.names)
    out = {
        "fitted": res.fitted(),
        "std": {k: _num(s) for k, s in zip(res.names, res.std)},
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
        "converged": res.converged,
        "message": res.message,
        "simulations": res.simulations,
        "model_file": model_file,
    }
    if posterior is not None:
        out["posterior"] = posterior.summary()
    return out


def fitted_model(res: FitResult, data_paths: Sequence[str | Path], base=None, note: str = "", posterior=None):
    """The Model of ``base`` (or an empty one) with the identifiable fitted values, each with its
    std, the data files' SHA-256 and the time; plus a ``[fit]`` summary.

    With ``posterior`` (a PosteriorResult): its samples become the ``[posterior]`` table (names,
    samples), each value's std is the posterior's (the Jacobian's stays in ``[fit]``
    ``jacobian_std``), and ``[fit]`` ``posterior`` says how the samples were drawn."""
    import dataclasses

    from featherstar.model import DataRef, Model, Provenance

    when = datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0).isoformat()
    refs = tuple(DataRef.of(p) for p in data_paths)
    feather = dict(base.feather) if base is not None else {}
    stds = res.std if posterior is None else np.where(res.identifiable, posterior.std, np.nan)
    if posterior is not None:
        note = (note + "; " if note else "") + f"std from the posterior ({len(posterior.samples)} samples)"
    for name, v, s, ok in zip(res.names, res.best, stds, res.identifiable):
        if ok:
            feather[name] = (float(v), Provenance("fitted", float(s) if math.isfinite(s) else None, refs, when, note))
    fit = {"parameters": list(res.names), "cost": res.cost, "converged": res.converged,
           "measurements": int(len(res.residuals)),
           "correlation": [[float(x) if math.isfinite(x) else 0.0 for x in row] for row in np.asarray(res.correlation)]}
    if res.unidentifiable_reason:
        fit["unidentifiable"] = res.unidentifiable_reason
    post: dict[str, Any] = {}
    if posterior is not None:
        fit["jacobian_std"] = {n: float(s) for n, s in zip(res.names, res.std) if math.isfinite(s)}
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
    """The text report's lines of fitted values (``value +- std`` or "not identifiable") and the reason."""
    for n in names:
        v, s = summary["fitted"][n], summary["std"][n]
        print(f"{n}: " + (f"{v:.5g} +- {s:.2g}{unit}" if v is not None else "not identifiable"))
    if reason:
        print(f"unidentifiable: {reason}")
