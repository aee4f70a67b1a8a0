"""Simulation beside measurement: per-design ratio and the rank agreement of the designs
(Spearman's rho and Kendall's tau, scipy.stats), since a design choice rests on ranks."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence, TypedDict

import numpy as np

from featherstar.calibrate.data import Measurement
from featherstar.calibrate.predict import predict


class _DesignRow(TypedDict):
    """One design of :func:`compare_thrust`'s summary (compare.json)."""

    label: str
    width_mm: float
    length_mm: float
    rise_s: float
    fall_s: float
    hold_s: float
    measured_N: float
    sigma_N: float
    simulated_N: float
    ratio: float | None
    source: str


def rank_agreement(measured: Sequence[float], simulated: Sequence[float]) -> dict[str, float | None]:
    """Spearman and Kendall coefficients with their p-values (None for fewer than 3 designs)."""
    from scipy import stats

    if len(measured) < 3:
        return {"spearman": None, "spearman_p": None, "kendall": None, "kendall_p": None}
    s = stats.spearmanr(measured, simulated)
    k = stats.kendalltau(measured, simulated)
    return {"spearman": float(s.statistic), "spearman_p": float(s.pvalue), "kendall": float(k.statistic),
            "kendall_p": float(k.pvalue)}


def compare_thrust(data: Sequence[Measurement], model, options, out: Path | None = None,
                   figures: bool = True) -> dict[str, Any]:
    """Simulate every measured design (with ``model``), return ratios and rank agreement; with
    ``out`` write compare.json and the grouped-bar figure there."""
    sim = predict(data, (), np.zeros((1, 0)), model, options)[0]
    designs: list[_DesignRow] = [
        {"label": m.label, "width_mm": m.width_mm, "length_mm": m.length_mm, "rise_s": m.stroke.rise,
         "fall_s": m.stroke.fall, "hold_s": m.stroke.hold, "measured_N": float(m.thrust_N),
         "sigma_N": float(m.sigma_N), "simulated_N": float(s),
         "ratio": float(s / m.thrust_N) if m.thrust_N else None, "source": m.source}
        for m, s in zip(data, sim)]
    ratios = [d["ratio"] for d in designs if d["ratio"] is not None and math.isfinite(d["ratio"])]
    summary: dict[str, Any] = {
        "designs": designs,
        "rank_agreement": rank_agreement([m.thrust_N for m in data], sim),
        "ratio_median": float(np.median(ratios)) if ratios else None,
        "model_file": getattr(model, "path", None),
        "files": [],
    }
    if out is not None:
        from featherstar.io import write_json_atomic

        if figures:
            from featherstar.calibrate.figures import grouped_bars

            summary["files"].append(str(grouped_bars(data, sim, out / "compare_thrust.png")))
        write_json_atomic(out / "compare.json", summary)
        summary["files"].append(str(out / "compare.json"))
    return summary
