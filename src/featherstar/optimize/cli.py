"""``featherstar optimize``: CMA-ES over feather and stroke, compared with the paper grid's best.

    featherstar optimize [--vary amplitude_deg thickness_mm] [--bound width_mm=20:45] [--servo]
                         [--evaluations 384] [--popsize 16] [--seed 1] [--store PATH] [--json]

Uses the same result store as ``featherstar sweep`` (default sweep/store.sqlite), so designs
already simulated there (the paper grid, an earlier search with the same seed) are not rerun.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

from featherstar.model.arguments import add_model_file_argument, model_from_args
from featherstar.cli_types import (input_file, int_at_least, nonempty_str, output_file, quantity)
from featherstar.optimize.defaults import (DEFAULT_BOUNDS, DEFAULT_EVALUATIONS, DEFAULT_POPSIZE, DEFAULT_SIGMA0,
                                           OPTIONAL_VARIABLES)

if TYPE_CHECKING:
    from featherstar.optimize.objective import Constraints
    from featherstar.sweep.options import SweepOptions
    from featherstar.sweep.store import ResultStore
    from featherstar.sweep.study import PosteriorChoice

# The search, the sweep's modules (numpy) and the kernels are imported by the functions that run
# the command, so that `featherstar optimize --help` answers at once (issue 14).

DEFAULT_STORE = "sweep/store.sqlite"


def parse_bound(text: str) -> tuple[str, tuple[float, float]]:
    """``NAME=LOW:HIGH`` -> (name, (low, high)); ValueError naming the text."""
    try:
        name, rng = text.split("=", 1)
        low, high = (float(v) for v in rng.split(":"))
    except ValueError:
        raise ValueError(f"--bound must look like width_mm=15:50, got {text!r}") from None
    from featherstar.optimize.space import Bound

    try:  # checked here, so that the message names the flag and its text
        Bound(name.strip(), low, high)
    except ValueError as exc:
        raise ValueError(f"--bound {text!r}: {exc}") from None
    return name.strip(), (low, high)


def load_optimize_config(path: str) -> tuple[SweepOptions, dict[str, tuple[float, float]]]:
    """[options], [drag.*] and [bounds] (name = [low, high]) of a TOML file, checked."""
    from featherstar.sweep.config import parse_options

    from featherstar.io import read_toml

    p = Path(path)
    doc = read_toml(p, "optimize config")     # missing, not TOML, not text: named
    if not doc:                                 # would run the whole default search without a word
        raise ValueError(f"optimize config {path!r} sets nothing: expected an [options], [drag] or [bounds] table "
                         "(docs/sweep.md)")
    unknown = set(doc) - {"options", "drag", "bounds"}
    if unknown:
        bad = sorted(unknown)[0]
        raise ValueError(f"{path}: unknown table or key {bad!r}; known: options, drag, bounds")
    bounds = {}
    if not isinstance(doc.get("bounds", {}), dict):
        raise ValueError(f"{path}: [bounds] must be a table of NAME = [low, high], got {doc['bounds']!r}")
    for name, value in doc.get("bounds", {}).items():
        if not (isinstance(value, list) and len(value) == 2):
            raise ValueError(f"bounds.{name} must be [low, high], got {value!r}")
        bounds[name] = (value[0], value[1])
    return parse_options(doc.get("options", {}), doc.get("drag", {}), p.parent), bounds


def grid_best(options: SweepOptions, store: ResultStore, constraints: Constraints, quiet: bool,
              posterior: PosteriorChoice | None = None) -> dict[str, Any]:
    """The paper grid's best (feasible) design at ``options``, computing what the store lacks;
    with ``posterior`` (the draws of the model's posterior), the best of the posterior mean
    (feasible under every draw), as ``sweep --model-file`` ranks it."""
    from featherstar.optimize.objective import feasible
    from featherstar.sweep.config import SweepSpec
    from featherstar.sweep.grid import paper_grid
    from featherstar.sweep.study import run_study

    spec = SweepSpec(paper_grid(), options, name="paper")
    study = run_study(spec, store, posterior)
    run, ds = study.run, study.dataset(store)
    if options.servo is not None:  # the optimiser's own feasibility test: reach and stall torque
        ok = feasible(ds, options, constraints)
        if "draw" in ok.dims:
            ok = ok.all("draw")
        if not bool(ok.any()):
            raise ValueError(f"no design of the paper grid meets the servo constraints (reach >= "
                             f"{constraints.min_reach:g} of the amplitude, torque <= stall); try --min-reach lower "
                             f"or --compare none")
        ds = ds.assign(mean_thrust=ds.mean_thrust.where(ok))
    from featherstar.sweep.analysis import best_design  # xarray: only when a grid is run

    best = best_design(ds)
    best["computed"] = run.computed
    return best


def _posterior_draws(args: argparse.Namespace, options: SweepOptions,
                     names: Sequence[str]) -> tuple[list[SweepOptions] | None, PosteriorChoice | None]:
    """(one SweepOptions per posterior draw, the draws) when the model file holds a posterior,
    else (None, None); the flags are checked by ``sweep.study.posterior_choice`` (refused without
    a posterior; a posterior over a searched parameter refused), before anything runs."""
    from featherstar.sweep.study import posterior_choice

    model = options.model
    choice = posterior_choice(model, names, (), args.posterior_draws, args.posterior_seed)
    if choice is None:
        return None, None
    from featherstar.sweep.posterior import draw_model

    draws = [dataclasses.replace(options, model=draw_model(model, r)) for r in choice.rows]
    return draws, choice


def _run(args: argparse.Namespace) -> int:
    from featherstar.optimize.cmaes import check_settings, optimize
    from featherstar.optimize.objective import Constraints
    from featherstar.optimize.space import SearchSpace
    from featherstar.sweep.options import SweepOptions, with_cli_overrides
    from featherstar.sweep.store import ResultStore

    options, bounds = load_optimize_config(args.config) if args.config else (SweepOptions(), {})
    options = with_cli_overrides(options, args.cycles, args.elements, args.servo, args.inflow_m_s)
    bounds |= dict(parse_bound(b) for b in args.bound or [])
    space = SearchSpace.default(tuple(args.vary or ()), bounds)
    model = model_from_args(args)  # --model-file: applied to every design (and the grid it compares with)
    if model is not None:
        from featherstar.model.modelfile import check_against_grid

        check_against_grid(model, space.names)
        options = dataclasses.replace(options, model=model)
    draws, posterior = _posterior_draws(args, options, space.names)
    constraints = Constraints(args.min_reach)
    check_settings(args.evaluations, args.popsize, args.seed, args.sigma0)  # before any simulation
    if args.start == "grid" and args.compare != "paper":
        raise ValueError("--start grid needs --compare paper (the grid's best is the start)")
    with ResultStore(args.store) as store:
        reference = grid_best(options, store, constraints, args.quiet, posterior) if args.compare == "paper" else None
        x0 = None
        if args.start == "grid":
            if reference is None:
                raise ValueError("--start grid needs --compare paper (the grid's best is the start)")
            x0 = {n: reference[n] for n in space.names}
        bar = None
        if not args.quiet and sys.stderr.isatty():
            from tqdm import tqdm

            bar = tqdm(total=args.evaluations, unit="design", file=sys.stderr, desc="optimize")
        try:
            result = optimize(space, options, store, evaluations=args.evaluations, popsize=args.popsize,
                              seed=args.seed, x0=x0, sigma0=args.sigma0, constraints=constraints,
                              progress=(lambda done, total: bar.update(min(done, total) - bar.n)) if bar else None,
                              draws=draws)
        finally:
            if bar:
                bar.close()
    out: dict[str, Any] = {
        "best": result.best,
        "evaluations": result.evaluations,
        "computed": result.computed,
        "generations": result.generations,
        "elapsed_s": round(result.elapsed_s, 3),
        "stop": result.stop,
        "history_N": list(result.history),
        "space": {b.name: [b.low, b.high] for b in space.bounds},
        "options": {"cycles": options.cycles, "elements": options.elements, "medium": options.medium.name,
                    "servo": options.servo is not None, "min_reach": constraints.min_reach,
                    "inflow_m_s": options.inflow},
        "seed": args.seed, "popsize": args.popsize,
    }
    if posterior is not None:
        total = options.model.posterior if options.model is not None else None
        out["posterior"] = {"draws": len(draws or ()), "seed": posterior.seed,
                            "rows": 0 if total is None else len(total), "objective": "thrust averaged over the draws"}
    if reference is not None:
        out["grid_best"] = reference
        g, b = reference["mean_thrust_N"], result.best.get("mean_thrust_N", math.nan)
        out["improvement_over_grid_percent"] = 100.0 * (b - g) / abs(g) if g else math.nan
    if args.json:
        from featherstar.output import print_json

        print_json(out)
        return 0
    best = result.best
    print(f"CMA-ES: {result.evaluations} designs in {result.generations} generations, {result.computed} simulated "
          f"({result.elapsed_s:.1f} s); stop: {result.stop}")
    spread = (f" +- {best['thrust_std_N'] * 1e3:.2f} over {best['draws']} posterior draws"
              if "thrust_std_N" in best else "")
    print("best: " + ", ".join(f"{n}={best[n]:g}" for n in space.names) +
          f": {best['mean_thrust_N'] * 1e3:.2f} mN{spread}{'' if best['feasible'] else ' (infeasible)'}")
    if reference is not None:
        print("paper grid best: " + ", ".join(f"{n}={reference[n]:g}" for n in ("width_mm", "length_mm", "rise_s",
                                                                              "fall_s", "hold_s")) +
              f": {reference['mean_thrust_N'] * 1e3:.2f} mN ({out['improvement_over_grid_percent']:+.1f} % by CMA-ES)")
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("optimize", help="CMA-ES search for the feather and stroke of most thrust",
                              description=__doc__.split("\n\n")[0].replace("``", ""))
    p.add_argument("--config", type=input_file, metavar="FILE.toml",
                   help="[options] (as for sweep), [drag.*] and [bounds] NAME = [low, high]")
    p.add_argument("--vary", nargs="+", choices=OPTIONAL_VARIABLES, help="also optimise these parameters")
    p.add_argument("--bound", type=nonempty_str, action="append", metavar="NAME=LOW:HIGH",
                   help="replace a bound (edge units); defaults "
                        + ", ".join(f"{k}={v[0]:g}:{v[1]:g}" for k, v in DEFAULT_BOUNDS.items()))
    p.add_argument("--evaluations", type=int_at_least(1, 1_000_000), default=DEFAULT_EVALUATIONS,
                   help=f"design budget (default {DEFAULT_EVALUATIONS})")
    p.add_argument("--popsize", type=int_at_least(2, 10_000), default=DEFAULT_POPSIZE,
                   help=f"designs per generation (default {DEFAULT_POPSIZE})")
    p.add_argument("--seed", type=int_at_least(1, 2**32 - 1), default=1, help="CMA-ES random seed (default 1)")
    p.add_argument("--sigma0", type=quantity("cma_sigma0"), default=DEFAULT_SIGMA0,
                   help=f"initial step on the unit cube (default {DEFAULT_SIGMA0})")
    p.add_argument("--start", choices=["center", "grid"], default="center",
                   help="start at the centre of the bounds (default) or at the paper grid's best")
    p.add_argument("--compare", choices=["paper", "none"], default="paper",
                   help="compare with the paper grid's best at the same options (default; uses the store)")
    p.add_argument("--cycles", type=quantity("cycles"), help="stroke periods per design (default 10)")
    p.add_argument("--elements", type=quantity("elements"), help="chain elements (default 10)")
    p.add_argument("--servo", action="store_true", help="simulate the servo and enforce its constraints")
    from featherstar.sweep.arguments import add_inflow_argument

    add_inflow_argument(p)
    p.add_argument("--min-reach", type=quantity("reach_fraction"), default=0.95,
                   help="with --servo: least fraction of the commanded amplitude the root must reach (default 0.95)")
    p.add_argument("--store", type=output_file(), default=DEFAULT_STORE,
                   help=f"result store (default {DEFAULT_STORE}, the sweep's)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    add_model_file_argument(p)
    from featherstar.sweep.arguments import add_posterior_arguments

    add_posterior_arguments(p, "score each candidate by its thrust averaged over K of the posterior's rows "
                               "(as sweep; K simulations per candidate)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_run)
