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
import hashlib
import json
import logging
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable

from featherstar.cli_types import (add_max_steps, input_file, nonempty_str, output_dir, output_file, positive_float,
                                   positive_int, quantity)
from featherstar.io import write_json_atomic
from featherstar.model.arguments import add_model_file_argument, model_from_args
from featherstar.sweep.defaults import DEFAULT_CHUNK_SIZE, DEFAULT_CONTROLLERS, DEFAULT_DRAWS, DEFAULT_SEED

if TYPE_CHECKING:
    from featherstar.sweep.config import SweepSpec
    from featherstar.sweep.posterior import PosteriorRun
    from featherstar.sweep.runner import SweepRun
    from featherstar.sweep.store import ResultStore

# The sweep's modules (numpy), the kernels and xarray are imported by the functions that run the
# command, so that `featherstar sweep --help` answers at once (issue 14).

log = logging.getLogger(__name__)

#: Bump when the dataset or figure layout changes (part of the manifest fingerprint).
OUTPUT_VERSION = "sweep-output-1"
DATASET_NAME = "sweep.nc"
STORE_NAME = "store.sqlite"


def spec_from_args(args: argparse.Namespace) -> SweepSpec:
    """The sweep the command line asks for (config checked before anything runs)."""
    from featherstar.sweep.config import load_config, paper_spec
    from featherstar.sweep.options import with_cli_overrides

    spec = paper_spec() if args.grid == "paper" else load_config(args.config)
    options = with_cli_overrides(spec.options, args.cycles, args.elements, args.servo)
    model = model_from_args(args)
    if model is not None:
        from featherstar.model.modelfile import check_against_grid
        from featherstar.sweep.posterior import check_posterior

        check_against_grid(model, spec.grid.names)
        check_posterior(model, spec.grid.names, [n for n, _ in spec.grid.fixed])
        options = dataclasses.replace(options, model=model)
    if (args.posterior_draws is not None or args.posterior_seed is not None) and (
            model is None or model.posterior is None):
        flag = "--posterior-draws" if args.posterior_draws is not None else "--posterior-seed"
        raise ValueError(f"{flag} needs a --model-file with a [posterior] table (samples to draw from), got "
                         f"{'no --model-file' if model is None else 'model file ' + repr(model.path) + ' without one'}")
    return spec if options is spec.options else dataclasses.replace(spec, options=options)


def fingerprint(spec: SweepSpec, keys: Iterable[str]) -> str:
    """SHA-256 over the grid's row keys in order (``SweepRun.keys``), the whole spec and the output
    version.

    The spec's text (``repr``: axes with their values, fixed values, drag-model names, options,
    the sweep's name) is in it besides the keys, because the outputs show more than the keys
    decide: two grids of the same designs under other drag-model names or another config name
    give other coordinate labels and titles.
    """
    from featherstar.feather.simulate import MODEL_VERSION

    h = hashlib.sha256(f"{OUTPUT_VERSION}|{MODEL_VERSION}|{spec!r}".encode())
    for key in keys:
        h.update(key.encode())
    return h.hexdigest()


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


def write_outputs(spec: SweepSpec, store: ResultStore, out: Path, run: SweepRun, figures: bool,
                  history: str = "featherstar.sweep.cli.write_outputs (Python API)",
                  posterior: PosteriorRun | None = None):
    """(dataset, written files, whether reused); skip rewriting when ``run`` computed nothing and
    the outputs are unchanged. ``posterior``: the run was a posterior sweep (its Dataset has draws)."""
    from featherstar.sweep.dataset import build_dataset, save_dataset

    def build():
        if posterior is None:
            return build_dataset(spec, store, run.keys)
        from featherstar.sweep.posterior import build_posterior_dataset

        return build_posterior_dataset(posterior, store)

    tag = [] if posterior is None else [f"posterior|{posterior.seed}|{posterior.total_rows}|{list(posterior.rows)}"]
    fp = fingerprint(spec, [*run.keys, *tag])
    manifest_path = out / "manifest.json"
    ds_path = out / DATASET_NAME
    if run.computed == 0 and manifest_path.is_file():
        try:
            manifest = json.loads(manifest_path.read_text())
            files = [out / entry["name"] for entry in manifest["files"]]
            fresh = (manifest.get("fingerprint") == fp and manifest.get("figures") == figures
                     and ds_path in files and all(_stat(out / e["name"]) == [e["size"], e["mtime_ns"]]
                                                  and _digest(out / e["name"]) == e["sha256"]
                                                  for e in manifest["files"]))
        except (OSError, ValueError, KeyError, TypeError):  # unreadable or an older layout: rewrite
            fresh = False
        if fresh:
            log.info("outputs in %s are up to date; nothing rewritten", out)
            # Rebuilt from the store rather than read back: no netCDF library to import (faster).
            return build(), files, True
    ds = build()
    files = [save_dataset(ds, ds_path, history=history)]
    if figures:
        from featherstar.sweep.figures import all_figures

        files += all_figures(ds, out / "figures")
    entries = [dict(zip(("name", "size", "mtime_ns"), [f.relative_to(out).as_posix(), *(_stat(f) or ())]))
               | {"sha256": _digest(f)} for f in files]
    write_json_atomic(manifest_path, {"fingerprint": fp, "figures": figures, "files": entries})
    return ds, files, False


def _digest(path: Path) -> str | None:
    """SHA-256 of a file's bytes (None when unreadable): a file damaged in place, even with its
    size and modification time restored, no longer matches the manifest."""
    h = hashlib.sha256()
    try:
        with open(path, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
    except OSError:
        return None
    return h.hexdigest()


def _stat(path: Path) -> list[int] | None:
    """[size, mtime_ns] of a file, None when it is missing (a changed file does not count as ours)."""
    try:
        st = path.stat()
    except OSError:
        return None
    return [st.st_size, st.st_mtime_ns]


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
    from featherstar.sweep.runner import run_sweep
    from featherstar.sweep.store import ResultStore
    from featherstar.sweep.suggest import format_suggestion, suggest

    spec = spec_from_args(args)
    if args.suggest is not None and args.suggest < 1:
        raise ValueError(f"--suggest K must be >= 1, got {args.suggest}")
    if args.controllers < 1:
        raise ValueError(f"--controllers N must be >= 1, got {args.controllers}")
    if args.chunk_size < 1:
        raise ValueError(f"--chunk-size must be >= 1, got {args.chunk_size}")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {str(out)!r} is a file, not a folder")
    store_path = Path(args.store) if args.store else out / STORE_NAME
    model = spec.options.model
    draws = 0
    if model is not None and model.posterior is not None:
        from featherstar.sweep.posterior import select_draws

        seed = DEFAULT_SEED if args.posterior_seed is None else args.posterior_seed
        draws = len(select_draws(len(model.posterior), args.posterior_draws or DEFAULT_DRAWS, seed))
    check_sweep_work(spec, args.max_steps, max(draws, 1))
    if args.scheduler:
        from featherstar.sweep.distributed import check_scheduler

        check_scheduler(args.scheduler, args.scheduler_timeout)  # before any work: fails fast, names it
    bar = _Bar(args.quiet)
    try:
        with ResultStore(store_path) as store:
            prun = None
            try:
                if draws:
                    from featherstar.sweep.posterior import run_posterior_sweep

                    prun = run_posterior_sweep(spec, store, args.posterior_draws or DEFAULT_DRAWS, seed,
                                               chunk_size=args.chunk_size, scheduler=args.scheduler, progress=bar,
                                               scheduler_timeout=args.scheduler_timeout)
                    run = prun.run
                else:
                    run = run_sweep(spec, store, chunk_size=args.chunk_size, scheduler=args.scheduler,
                                    progress=bar, scheduler_timeout=args.scheduler_timeout)
            finally:
                bar.close()
            ds, files, reused = write_outputs(spec, store, out, run, not args.no_figures, history=args.command_line,
                                              posterior=prun)
    except TimeoutError as exc:  # the store stayed locked by another process
        print(f"featherstar: error: {exc}", file=sys.stderr)
        return 1
    from featherstar.sweep.analysis import best_design, controller_stats, design_view

    best = best_design(ds)
    ranking = controller_stats(ds)
    result: dict[str, Any] = {
        "grid": spec.name,
        "designs": spec.grid.size,
        "computed": run.computed,
        "stored": run.stored,
        "diverged": run.diverged,
        "elapsed_s": round(run.elapsed_s, 3),
        "store": str(store_path),
        "dataset": str(out / DATASET_NAME),
        "files": [str(f) for f in files],
        "outputs_reused": reused,
        "options": {"cycles": spec.options.cycles, "elements": spec.options.elements,
                    "medium": spec.options.medium.name, "servo": spec.options.servo is not None},
        "best": best,
        "controllers": [{k: c[k] for k in ("rank", "label", "mean_N", "std_N")} for c in ranking],
    }
    if prun is not None:
        from featherstar.sweep.posterior import uncertain_ranking

        result["posterior"] = {"names": list(prun.names), "rows": prun.total_rows, "draws": prun.draws,
                               "seed": prun.seed, "draw_rows": [r + 1 for r in prun.rows],
                               "simulations": run.designs} | uncertain_ranking(ds)
    if args.suggest is not None:
        result["suggest"] = suggest(design_view(ds), args.suggest, args.controllers)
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
    p.add_argument("--posterior-draws", type=positive_int, metavar="K",
                   help=f"with a model file holding a [posterior]: run the grid under K of its rows (evenly spread, "
                        f"seeded; all when fewer; default {DEFAULT_DRAWS})")
    p.add_argument("--posterior-seed", type=positive_int, metavar="N",
                   help=f"seed of the choice of posterior rows (default {DEFAULT_SEED})")
    p.add_argument("--scheduler", type=nonempty_str, metavar="ADDRESS",
                   help="run chunks on a Dask cluster (tcp://host:8786)")
    p.add_argument("--scheduler-timeout", type=positive_float, default=10.0, metavar="S",
                   help="seconds to wait for the scheduler to answer (default 10)")
    p.add_argument("--suggest", type=positive_int, metavar="K",
                   help="propose the top-K geometries x top controllers + a control")
    p.add_argument("--controllers", type=positive_int, default=DEFAULT_CONTROLLERS, metavar="N",
                   help=f"top controllers per suggested geometry (default {DEFAULT_CONTROLLERS}, as the source)")
    p.add_argument("--chunk-size", type=positive_int, default=DEFAULT_CHUNK_SIZE, metavar="N",
                   help=f"designs per simulate batch and per store transaction (default {DEFAULT_CHUNK_SIZE})")
    p.add_argument("--cycles", type=quantity("cycles"), help="override the stroke periods per design")
    p.add_argument("--elements", type=quantity("elements"), help="override the chain elements per feather")
    p.add_argument("--servo", action="store_true", help="simulate the servo model between command and root")
    p.add_argument("--no-figures", action="store_true", help="do not draw the figures")
    add_max_steps(p)
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_run)
