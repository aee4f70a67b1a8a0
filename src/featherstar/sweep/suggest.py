"""Propose the designs worth building, as the source chose its experiments from its sweep.

The source took five geometries, ran each with its six best controllers and one poor controller
as a control. ``suggest`` does the same from a sweep: the ``k`` geometries of highest best-thrust
(``analysis.geometry_ranking``), the ``controllers`` controllers of highest mean thrust across
all geometries (``analysis.controller_stats``), and the controller of lowest mean thrust as the
control; every geometry x controller pair is listed with the sweep's predicted thrust.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from featherstar.design.parameters import CONTROLLER
from featherstar.errors import require_int_at_least
from featherstar.sweep.defaults import DEFAULT_CONTROLLERS

if TYPE_CHECKING:  # xarray and the analysis are imported by suggest(), so the CLI parser stays light
    import xarray as xr


def suggest(ds: xr.Dataset, k: int, controllers: int = DEFAULT_CONTROLLERS) -> dict[str, Any]:
    """The top-``k`` geometries x top-``controllers`` controllers, plus one poor control controller.

    Returns a dict: ``geometries`` (ranked rows), ``controllers`` (rows with ``role`` "top" or
    "control"), ``designs`` (every pair, with ``role`` and ``predicted_thrust_N``).
    """
    require_int_at_least("--suggest K", k, 1)
    require_int_at_least("number of controllers", controllers, 1)
    from featherstar.sweep.analysis import controller_stats, geometry_ranking

    geoms = geometry_ranking(ds)[:k]
    ranked = controller_stats(ds)
    top = ranked[: min(controllers, max(1, len(ranked) - 1))]
    chosen = [dict(c, role="top") for c in top]
    if len(ranked) > len(top):
        chosen.append(dict(ranked[-1], role="control"))
    designs = []
    for g in geoms:
        gsel = {d: g[d] for d in g if d in ds.mean_thrust.dims}
        for c in chosen:
            csel = {d: c[d] for d in CONTROLLER if d in ds.mean_thrust.dims}
            thrust = float(ds.mean_thrust.sel(gsel | csel).values)
            designs.append(gsel | {d: c[d] for d in CONTROLLER if d in c} |
                           {"controller": c["label"], "role": c["role"], "predicted_thrust_N": thrust})
    return {"geometries": geoms, "controllers": chosen, "designs": designs}


def format_suggestion(s: dict[str, Any]) -> str:
    """Plain-text table of a suggestion (for the terminal)."""
    lines = ["geometries (best thrust across controllers):"]
    for g in s["geometries"]:
        geo = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in g.items()
                        if k not in ("best_thrust_N", "best_controller", "mean_thrust_N", "rank"))
        lines.append(f"  {g['rank']:>3}. {geo}: {g['best_thrust_N'] * 1e3:.2f} mN with {g['best_controller']}")
    lines.append("controllers (mean thrust across geometries):")
    for c in s["controllers"]:
        lines.append(f"  {c['rank']:>3}. {c['label']}: {c['mean_N'] * 1e3:.2f} +- {c['std_N'] * 1e3:.2f} mN"
                     f"{'  (control)' if c['role'] == 'control' else ''}")
    lines.append(f"{len(s['designs'])} designs to build and test")
    return "\n".join(lines)
