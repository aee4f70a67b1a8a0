"""``featherstar sweep``: run a design grid resumably, save its Dataset and figures, suggest designs.

    featherstar sweep --grid paper [--out DIR] [--json] [--scheduler ADDRESS] [--suggest K]
    featherstar sweep --config FILE.toml ...

Writes DIR/store.sqlite (every finished design, by hash), DIR/sweep.nc (the Dataset, netCDF-4),
DIR/figures/{heatmap,controllers,parameters}.{png,svg} and DIR/manifest.json. A second run of
the same command computes only what the store lacks; a run that computed nothing and whose
outputs are already those of this grid (manifest fingerprint, and every listed file with the
size, modification time and SHA-256 of its content it was written with) rewrites nothing.

With ``--model-file F`` whose file holds a ``[posterior]``, the grid runs once per posterior draw
(``--posterior-draws K`` of its rows, ``featherstar.sweep.posterior``): the Dataset gains a
``draw`` dimension and the summaries thrust_mean, thrust_std, p_best and rank_mean, the heat map a
P(best) panel, and the summary names the designs most likely best.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from featherstar.cli_types import (add_max_steps, input_file, int_at_least, nonempty_str, output_dir, output_file,
                                   quantity)
from featherstar.model.arguments import add_model_file_argument, model_from_args
from featherstar.sweep.arguments import add_inflow_argument
from featherstar.sweep.defaults import DEFAULT_CHUNK_SIZE, DEFAULT_CONTROLLERS, DISTRIBUTED_CHUNK_SIZE

if TYPE_CHECKING:
    from featherstar.sidecar import Sidecar
    from featherstar.sweep.config import SweepSpec
    from featherstar.sweep.study import PosteriorChoice
    from featherstar.sweep.summary import SweepSummary

# The sweep's modules (numpy), the kernels and xarray are imported by the functions that run the
# command, so that `featherstar sweep --help` answers at once (issue 14).

log = logging.getLogger(__name__)

STORE_NAME = "store.sqlite"


def spec_from_args(args: argparse.Namespace) -> tuple[SweepSpec, PosteriorChoice | None]:
    """The sweep the command line asks for and its posterior draws (None: no posterior), all
    checked before anything runs."""
    from featherstar.sweep.config import load_config, paper_spec
    from featherstar.sweep.options import with_cli_overrides
    from featherstar.sweep.study import posterior_choice

    spec = paper_spec() if args.grid == "paper" else load_config(args.config)
    options = with_cli_overrides(spec.options, args.cycles, args.elements, args.servo, args.inflow_m_s)
    model = model_from_args(args)
    if model is not None:
        from featherstar.model.modelfile import check_against_grid

        check_against_grid(model, spec.grid.names)
        options = dataclasses.replace(options, model=model)
    choice = posterior_choice(model, spec.grid.names, [n for n, _ in spec.grid.fixed], args.posterior_draws,
                              args.posterior_seed)
    return (spec if options is spec.options else dataclasses.replace(spec, options=options)), choice


class _Bar:
    """tqdm progress bar on stderr (only on a terminal, and not with --quiet)."""

    def __init__(self, quiet: bool) -> None:
        self.enabled = not quiet and sys.stderr.isatty()
        self.bar: Any = None

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled or total == 0:
            return
        if self.bar is None:
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="design", file=sys.stderr, desc="sweep", smoothing=0.1)
        self.bar.update(done - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def check_sweep_work(spec: SweepSpec, limit: int, draws: int = 1) -> None:
    """Refuse a grid whose estimated steps (times ``draws`` posterior draws) exceed ``limit``
    (--max-steps) before anything runs.

    Counts every design of the grid, stored or not (conservative: a resumed run may do less); from
    the first ``work.SAMPLE_DESIGNS`` designs scaled to the grid's size when it is larger.
    """
    from itertools import islice

    from featherstar.sweep.runner import iter_tasks
    from featherstar.work import SAMPLE_DESIGNS, batch_steps, check_work

    sample = [(t.feather, t.stroke, o) for t, o in islice(iter_tasks(spec), SAMPLE_DESIGNS)]
    what = f"this sweep of {spec.grid.size} designs" + (f" x {draws} posterior draws" if draws > 1 else "")
    check_work(batch_steps(sample, spec.grid.size * draws), limit, what, f"--cycles {spec.options.cycles}")


def _run(args: argparse.Namespace) -> int:
    import contextlib

    from featherstar.sidecar import start_sidecar
    from featherstar.sweep.outputs import DATASET_NAME
    from featherstar.sweep.store import ResultStore
    from featherstar.sweep.study import run_study
    from featherstar.sweep.suggest import format_suggestion
    from featherstar.sweep.summary import helper_worthwhile, prepare_steps

    spec, choice = spec_from_args(args)
    if args.suggest is not None and args.suggest < 1:
        raise ValueError(f"--suggest K must be >= 1, got {args.suggest}")
    if args.controllers < 1:
        raise ValueError(f"--controllers N must be >= 1, got {args.controllers}")
    if args.chunk_size is None:
        args.chunk_size = DISTRIBUTED_CHUNK_SIZE if args.scheduler else DEFAULT_CHUNK_SIZE
    if args.chunk_size < 1:
        raise ValueError(f"--chunk-size must be >= 1, got {args.chunk_size}")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {str(out)!r} is a file, not a folder")
    store_path = Path(args.store) if args.store else out / STORE_NAME
    check_sweep_work(spec, args.max_steps, len(choice.rows) if choice is not None else 1)
    figures = not args.no_figures
    # The outputs' imports (xarray, h5netcdf, matplotlib: ~1 s, dask hidden) run in a helper forked
    # now, on the core that the start (numba's import and cache load) leaves idle; it then writes them.
    helper = start_sidecar(prepare_steps(figures)) if helper_worthwhile(figures, args.own_process) else None
    with helper if helper is not None else contextlib.nullcontext():
        if args.scheduler:
            from featherstar.sweep.distributed import check_scheduler

            check_scheduler(args.scheduler, args.scheduler_timeout)  # before any work: fails fast, names it
        bar = _Bar(args.quiet)
        try:
            with ResultStore(store_path) as store:
                try:
                    study = run_study(spec, store, choice, chunk_size=args.chunk_size, scheduler=args.scheduler,
                                      progress=bar, scheduler_timeout=args.scheduler_timeout)
                finally:
                    bar.close()
            summary = _write_outputs(helper, study, store_path, out, figures, args.command_line, args.suggest,
                                     args.controllers)
        except TimeoutError as exc:  # the store stayed locked by another process
            print(f"featherstar: error: {exc}", file=sys.stderr)
            return 1
    run, prun = study.run, study.posterior
    best, ranking = summary.best, summary.ranking
    result: dict[str, Any] = {
        "grid": spec.name,
        "designs": spec.grid.size,
        "computed": run.computed,
        "stored": run.stored,
        "diverged": run.diverged,
        "elapsed_s": round(run.elapsed_s, 3),
        "store": str(store_path),
        "dataset": str(out / DATASET_NAME),
        "files": [str(f) for f in summary.files],
        "outputs_reused": summary.reused,
        "options": {"cycles": spec.options.cycles, "elements": spec.options.elements,
                    "medium": spec.options.medium.name, "servo": spec.options.servo is not None,
                    "inflow_m_s": spec.options.inflow},
        "best": best,
        "controllers": [{k: c[k] for k in ("rank", "label", "mean_N", "std_N")} for c in ranking],
    }
    if prun is not None:
        result["posterior"] = {"names": list(prun.names), "rows": prun.total_rows, "draws": prun.draws,
                               "seed": prun.seed, "draw_rows": [r + 1 for r in prun.rows],
                               "simulations": run.designs} | (summary.posterior or {})
    if args.suggest is not None:
        result["suggest"] = summary.suggest
    if args.json:
        from featherstar.output import print_json

        print_json(result)
        return 0
    pairs = f" x {prun.draws} posterior draws" if prun is not None else ""
    print(f"{spec.name}: {spec.grid.size} designs{pairs}, {run.computed} computed, {run.stored} from the store"
          f"{f', {run.diverged} diverged' if run.diverged else ''} ({run.elapsed_s:.1f} s)")
    print(f"dataset: {out / DATASET_NAME}; store: {store_path}")
    swept = ", ".join(f"{k}={best[k]:g}" if isinstance(best[k], float) else f"{k}={best[k]}" for k in spec.grid.names)
    print(f"best: {swept}: {best['mean_thrust_N'] * 1e3:.2f} mN{'' if best['periodic'] else ' (not yet periodic)'}")
    print(f"best controller {ranking[0]['label']}, worst {ranking[-1]['label']} (mean across geometries)")
    if prun is not None:
        from featherstar.sweep.posterior import format_ranking

        print(format_ranking(result["posterior"]))
    if args.suggest is not None:
        print(format_suggestion(result["suggest"]))
    return 0


def _write_outputs(helper: Sidecar | None, *step: Any) -> SweepSummary:
    """``summary.write_and_summarise(*step)`` in the helper, or here without one or when the
    helper died during it (the store is whole and every output is written atomically, so the
    outputs are simply written again)."""
    from featherstar.sidecar import SidecarError
    from featherstar.sweep.summary import write_and_summarise

    if helper is not None:
        try:
            return helper.call(write_and_summarise, *step)
        except SidecarError as exc:
            log.warning("%s; writing the outputs in this process instead", exc)
    return write_and_summarise(*step)


def register(subparsers) -> None:
    p = subparsers.add_parser("sweep", help="run a feather design grid (resumable; local or Dask)",
                              description=__doc__.split("\n\n")[0].replace("``", ""))
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--grid", choices=["paper"], help="a built-in grid: 'paper' (the source's 384 designs)")
    src.add_argument("--config", type=input_file, metavar="FILE.toml",
                     help="a grid and options in TOML (see docs/sweep.md)")
    p.add_argument("--out", type=output_dir, default="sweep", metavar="DIR", help="output folder (default: ./sweep)")
    p.add_argument("--store", type=output_file(), metavar="PATH", help="result store (default: DIR/store.sqlite)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    add_model_file_argument(p)
    from featherstar.sweep.arguments import add_posterior_arguments

    add_posterior_arguments(p, "run the grid under K of its rows (evenly spread, seeded; all when fewer)")
    p.add_argument("--scheduler", type=nonempty_str, metavar="ADDRESS",
                   help="run chunks on a Dask cluster (tcp://host:8786)")
    p.add_argument("--scheduler-timeout", type=quantity("scheduler_timeout_s"), default=10.0, metavar="S",
                   help="seconds to wait for the scheduler to answer (default 10)")
    p.add_argument("--suggest", type=int_at_least(1, 10_000, "each suggestion is a design to build and test"),
                   metavar="K",
                   help="propose the top-K geometries x top controllers + a control")
    p.add_argument("--controllers", type=int_at_least(1, 10_000, "a grid holds at most thousands of controllers"),
                   default=DEFAULT_CONTROLLERS, metavar="N",
                   help=f"top controllers per suggested geometry (default {DEFAULT_CONTROLLERS}, as the source)")
    p.add_argument("--chunk-size", type=int_at_least(1, 100_000, "a chunk is held in memory and written in one "
                                                             "transaction"), metavar="N",
                   help=f"designs per simulate batch and per store transaction at most (default {DEFAULT_CHUNK_SIZE}, "
                        f"{DISTRIBUTED_CHUNK_SIZE} with --scheduler)")
    p.add_argument("--cycles", type=quantity("cycles"), help="override the stroke periods per design")
    p.add_argument("--elements", type=quantity("elements"), help="override the chain elements per feather")
    p.add_argument("--servo", action="store_true", help="simulate the servo model between command and root")
    add_inflow_argument(p)
    p.add_argument("--no-figures", action="store_true", help="do not draw the figures")
    add_max_steps(p)
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_run)
