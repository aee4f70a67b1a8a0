"""Report section: the design study (SPEC part A) beside what the source reports.

Runs the paper grid (384 designs, 10 cycles; ``quick``: a 48-design sub-grid at 3 cycles) into
the report folder's store (``sweep/store.sqlite``, so a rerun of the report simulates nothing),
draws the heat map and controller figures, compares the best design with the source's
experimental best p* = [40 mm, 120 mm, 0.1 s, 0.5 s, 0 s], ranks the controllers beside the
source's (controller 1 = [0.1, 0.5, 0] best in experiments, controller 2 = [0.1, 1, 1] second),
lists the suggested experiment set beside the source's, runs a short CMA-ES search, and checks
whether the servo model keeps up with controller 1 (the source saw it fall short of 40 deg).

With a model file (``model``, ``featherstar reproduce --model-file F``) every design takes its
values; when the file holds a ``[posterior]``, the grid runs under ``REPORT_DRAWS`` of its draws
(``featherstar.sweep.posterior``): the tables then rank designs by their posterior-mean thrust, the
heat map gains a P(best) panel, and a table lists the designs most likely best with their
probabilities and whether the ranking is robust.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from featherstar.design import presets
from featherstar.design.parameters import edge_values
from featherstar.feather import simulate
from featherstar.optimize import SearchSpace, optimize
from featherstar.report.section import Section
from featherstar.stroke import ServoModel
from featherstar.sweep.analysis import best_design, controller_stats, design_view
from featherstar.sweep.config import SweepSpec, paper_spec
from featherstar.sweep.dataset import save_dataset
from featherstar.sweep.figures import controllers, heatmap, parameters
from featherstar.sweep.grid import Axis, Grid
from featherstar.sweep.options import SweepOptions, design_objects
from featherstar.sweep.posterior import uncertain_ranking
from featherstar.sweep.store import ResultStore
from featherstar.sweep.study import posterior_choice, run_study
from featherstar.sweep.suggest import suggest

#: The source's experimental best design p* (SPEC part A) in edge units, as the Dataset's coordinates.
P_STAR = edge_values(presets.P_STAR)
#: The source's controllers 1 (best) and 2 (second) in experiments, [rise, fall, hold] s.
SOURCE_CONTROLLERS = {"controller 1": "[0.1, 0.5, 0]", "controller 2": "[0.1, 1, 1]"}
#: Geometries [w, l] mm the source took to experiments.
SOURCE_GEOMETRIES = [(25, 120), (25, 140), (32.5, 130), (40, 120), (40, 140)]
#: Posterior draws of the report's sweep (full, quick). Each draw is one more grid (full: 384 designs
#: at 10 cycles, about 18 s on 2 cores); 16 draws estimate P(best) to a standard error of at most
#: 0.125, enough to tell a robust ranking (>= 0.9) from a fragile one; `featherstar sweep` takes 32.
REPORT_DRAWS = {False: 16, True: 4}


def quick_spec() -> SweepSpec:
    """48 designs at 3 cycles holding p* and both named controllers (a few seconds)."""
    grid = Grid(axes=(Axis("width_mm", (25.0, 40.0, 50.0)), Axis("length_mm", (80.0, 120.0)),
                      Axis("rise_s", (0.1, 0.5)), Axis("fall_s", (0.5, 1.0)), Axis("hold_s", (0.0, 1.0))))
    return SweepSpec(grid, SweepOptions(cycles=3), name="paper-quick")


def _servo_check(options: SweepOptions) -> dict:
    values = options.defaults() | P_STAR
    feather, stroke, opts = design_objects(values, options)
    ds = simulate(feather, stroke, dataclasses.replace(opts, servo=ServoModel()))
    spc = opts.samples_per_cycle
    reached = float(np.degrees(ds.root_angle.values[-spc:].max()))
    return {"commanded_deg": values["amplitude_deg"], "reached_deg": reached,
            "mean_thrust_servo_N": float(ds.mean_thrust)}


def uncertainty_lines(summary: dict[str, Any], names: list[str], rows: int) -> list[str]:
    """Markdown of ``featherstar.sweep.posterior.uncertain_ranking``'s ``summary`` (a posterior
    of ``rows`` samples over ``names``)."""
    swept = ("width_mm", "length_mm", "rise_s", "fall_s", "hold_s")
    fmt = lambda d: "[" + ", ".join(f"{d[k]:g}" for k in swept if k in d) + "]"  # noqa: E731
    b = summary["best_of_mean"]
    lo, hi = summary["p_best_interval"]
    lines = [
        f"Design under uncertainty: the model file's posterior ({rows} samples of {', '.join(names)}), "
        f"{summary['draws']} draws, each a whole grid. Designs most likely best (P(best): the fraction of draws "
        "in which the design has the grid's highest thrust):",
        "",
        "| P(best) | design [w mm, l mm, rise s, fall s, hold s] | thrust mean +- std over draws [mN] | mean rank |",
        "|---|---|---|---|",
    ]
    for r in summary["most_likely_best"]:
        lines.append(f"| {r['p_best']:.2f} | {fmt(r)} | {r['thrust_mean_N'] * 1e3:.2f} +- "
                     f"{r['thrust_std_N'] * 1e3:.2f} | {r['rank_mean']:.1f} |")
    lines += [
        "",
        f"The best design of the posterior mean, {fmt(b)} ({b['thrust_mean_N'] * 1e3:.2f} +- "
        f"{b['thrust_std_N'] * 1e3:.2f} mN), is the best in {b['p_best']:.0%} of the draws (95 % interval "
        f"{lo:.2f}-{hi:.2f} from {summary['draws']} draws); choosing it costs {summary['expected_regret_N'] * 1e3:.2f} "
        f"mN ({summary['regret_fraction']:.1%}) against each draw's own best on average, and "
        f"{summary['credible_set_90']} design(s) together hold P(best) >= 0.9. The ranking is "
        f"**{'robust' if summary['robust'] else 'not robust'}** ({summary['rule']}).",
    ]
    return lines


def reproduce_section(out_dir: Path, quick: bool,
                      history: str = "featherstar.report.sweep (Python API)", model: Any = None) -> Section:
    """The design-study section; ``model`` (featherstar.model.Model or None): the model file every
    design takes (with a posterior: the grid under ``REPORT_DRAWS[quick]`` of its draws)."""
    out_dir = Path(out_dir)
    folder = out_dir / "sweep"
    spec = quick_spec() if quick else paper_spec()
    choice = None
    if model is not None:
        from featherstar.model.modelfile import check_against_grid

        check_against_grid(model, spec.grid.names)
        choice = posterior_choice(model, spec.grid.names, [n for n, _ in spec.grid.fixed],
                                  REPORT_DRAWS[quick] if model.posterior is not None else None)
        spec = dataclasses.replace(spec, options=dataclasses.replace(spec.options, model=model))
    with ResultStore(folder / "store.sqlite") as store:
        study = run_study(spec, store, choice)
        run, prun = study.run, study.posterior
        ds = study.dataset(store)
        # The search runs at the model file's point values (its [feather] table), not over draws.
        search = optimize(SearchSpace.default(), spec.options, store, evaluations=16 if quick else 192,
                          popsize=8 if quick else 16, seed=1)
    save_dataset(ds, folder / "sweep.nc", history=history)
    figs = heatmap(ds, folder / "heatmap") + controllers(ds, folder / "controllers") + parameters(
        ds, folder / "parameters")
    view = design_view(ds)  # a posterior sweep: every design's posterior mean
    best = best_design(ds)
    stats = controller_stats(ds)
    rank_of = {s["label"]: s for s in stats}
    thrust = view.mean_thrust
    p_star_thrust = float(thrust.sel(P_STAR))
    p_star_rank = int((thrust.values > p_star_thrust).sum()) + 1
    sug = suggest(view, 5)
    servo = _servo_check(spec.options)
    rel = lambda p: p.relative_to(out_dir).as_posix()  # noqa: E731
    swept = ("width_mm", "length_mm", "rise_s", "fall_s", "hold_s")
    fmt = lambda d: "[" + ", ".join(f"{d[k]:g}" for k in swept) + "]"  # noqa: E731
    draws = f" x {prun.draws} posterior draws" if prun is not None else ""
    every_draw = " in every draw" if prun is not None else ""
    lines = [
        ("Quick run: a 48-design sub-grid at 3 cycles. " if quick
         else "The paper grid: 384 designs, 10 cycles each. ") +
        f"{spec.grid.size} designs{draws}, {run.computed} simulated in this run ({run.stored} from the store, "
        f"{int(view.periodic.sum())} periodic within 1 % by the last cycle{every_draw}), "
        f"{run.elapsed_s:.1f} s." + (" Thrusts below are posterior means." if prun is not None else ""),
        "",
        "| | design [w mm, l mm, rise s, fall s, hold s] | mean thrust [mN] |",
        "|---|---|---|",
        f"| source's experimental best p* | {fmt(P_STAR)} | {p_star_thrust * 1e3:.2f} (rank {p_star_rank} of "
        f"{thrust.size} here) |",
        f"| best of our grid | {fmt(best)} | {best['mean_thrust_N'] * 1e3:.2f} |",
        f"| CMA-ES, {search.evaluations} designs | {fmt(search.best)} | {search.best['mean_thrust_N'] * 1e3:.2f} |",
        "",
        "Controllers ranked by mean thrust across geometries (source: controller 1 = [0.1, 0.5, 0] best in "
        "experiments, controller 2 = [0.1, 1, 1] second; the source's simulated ranking is not given):",
        "",
        "| rank | controller [rise, fall, hold] s | mean +- std [mN] | source |",
        "|---|---|---|---|",
    ]
    names = {v: k for k, v in SOURCE_CONTROLLERS.items()}
    for s in stats:
        lines.append(f"| {s['rank']} | {s['label']} | {s['mean_N'] * 1e3:.2f} +- {s['std_N'] * 1e3:.2f} | "
                     f"{names.get(s['label'], '')} |")
    geoms = ", ".join(f"[{g['width_mm']:g}, {g['length_mm']:g}]" for g in sug["geometries"])
    ctrls = ", ".join(c["label"] for c in sug["controllers"] if c["role"] == "top")
    control = [c["label"] for c in sug["controllers"] if c["role"] == "control"]
    lines += [
        "",
        f"Suggested experiments (`featherstar sweep --suggest 5`): geometries {geoms} mm with controllers {ctrls}"
        f"{' and ' + control[0] + ' as the poor control' if control else ''}. The source chose "
        + ", ".join(f"[{w:g}, {length:g}]" for w, length in SOURCE_GEOMETRIES)
        + " mm with its six best controllers and one "
        "poor one ([32.5, 130] is off its own grid).",
        "",
        f"Servo model (MG996R class) on p*: commanded {servo['commanded_deg']:g} deg, the root reaches "
        f"{servo['reached_deg']:.1f} deg (the source: with controller 1 the servo did not reach 40 deg); mean "
        f"thrust {servo['mean_thrust_servo_N'] * 1e3:.2f} mN with the servo.",
        "",
        f"![heat map]({rel(figs[0])}) ![controllers]({rel(figs[2])})",
        "",
        f"Thrust against each parameter: [{rel(figs[4])}]({rel(figs[4])}). Dataset: `{rel(folder / 'sweep.nc')}`.",
    ]
    summary = uncertain_ranking(ds) if prun is not None else None
    if summary is not None and prun is not None:
        lines += ["", *uncertainty_lines(summary, list(prun.names), prun.total_rows)]
    data: dict[str, Any] = {
        "designs": spec.grid.size, "computed": run.computed, "periodic": int(view.periodic.sum()),
        "best": best, "p_star": {**P_STAR, "mean_thrust_N": p_star_thrust, "rank": p_star_rank},
        "controllers": [{k: s[k] for k in ("rank", "label", "mean_N", "std_N")} for s in stats],
        "controller_1_rank": rank_of.get(SOURCE_CONTROLLERS["controller 1"], {}).get("rank"),
        "controller_2_rank": rank_of.get(SOURCE_CONTROLLERS["controller 2"], {}).get("rank"),
        "suggest_geometries": [[g["width_mm"], g["length_mm"]] for g in sug["geometries"]],
        "cma_es": {"best": search.best, "evaluations": search.evaluations, "computed": search.computed},
        "servo_p_star": servo,
        "grid_cycles": spec.options.cycles,
    }
    if summary is not None and prun is not None:
        data["posterior"] = {"names": list(prun.names), "rows": prun.total_rows, "draws": prun.draws,
                             "draw_rows": [r + 1 for r in prun.rows], "simulations": run.designs} | summary
    if not math.isfinite(p_star_thrust):
        data["p_star"]["note"] = "diverged"
    return Section(title="Design study: the paper's sweep and an optimiser", markdown="\n".join(lines), data=data)
