"""The sweep's figures (matplotlib, Agg), each saved atomically as PNG and SVG.

- ``heatmap``: best thrust across controllers over (width, length), best cell marked; for a
  posterior sweep (a ``draw`` dimension) the best posterior-mean thrust +- its spread over the
  draws, beside P(best) of each cell (summed over its controllers);
- ``controllers``: mean and spread (std, min-max) of thrust per controller across geometries,
  best and worst named;
- ``parameters``: thrust against each swept parameter (best and mean over the others, min-max band).

``controllers`` and ``parameters`` read a posterior sweep through ``analysis.design_view`` (the
posterior mean of every design).
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import signal
import sys
import warnings
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path

import numpy as np
import xarray as xr

from featherstar.design.parameters import PARAMETERS
from featherstar.figures import pyplot
from featherstar.figures import save_figure as save_one
from featherstar.sweep.analysis import controller_stats, design_view

log = logging.getLogger(__name__)

FORMATS = ("png", "svg")
MN = 1e3  # N -> mN for labels


def save_figure(fig, stem: Path) -> list[Path]:
    """Save ``fig`` as ``stem.png`` and ``stem.svg`` atomically; close it; return the paths.

    The layout is fitted once for both files (``tight_layout``, unless the figure has its own
    layout engine), not per file: ``bbox_inches="tight"`` drew every figure twice per file, half
    of the figures' time."""
    if fig.get_layout_engine() is None:
        fig.tight_layout()
    return [save_one(fig, stem.with_suffix(f".{fmt}"), dpi=150, tight=False, format=fmt) for fmt in FORMATS]


def heatmap(ds: xr.Dataset, stem: Path) -> list[Path]:
    """Best thrust across controllers (max over every other dim) over (width, length) [mN]."""
    if "width_mm" not in ds.mean_thrust.dims or "length_mm" not in ds.mean_thrust.dims:
        log.info("heat map skipped: the grid does not sweep both width_mm and length_mm")
        return []
    if "draw" in ds.dims:
        return posterior_heatmap(ds, stem)
    plt = pyplot()
    others = [d for d in ds.mean_thrust.dims if d not in ("width_mm", "length_mm")]
    best = (ds.mean_thrust.max(others) if others else ds.mean_thrust).transpose("length_mm", "width_mm") * MN
    vals = best.values
    fig, ax = plt.subplots(figsize=(1.0 + 0.8 * vals.shape[1], 1.2 + 0.7 * vals.shape[0]))
    im = ax.imshow(vals, origin="lower", cmap="viridis", aspect="auto")
    ax.set_xticks(range(vals.shape[1]), [f"{v:g}" for v in best.width_mm.values])
    ax.set_yticks(range(vals.shape[0]), [f"{v:g}" for v in best.length_mm.values])
    ax.set_xlabel("width [mm]")
    ax.set_ylabel("length [mm]")
    finite = np.isfinite(vals)
    for (i, j), v in np.ndenumerate(vals):
        if finite[i, j]:
            ax.text(j, i, f"{v:.1f}", ha="center", va="center", fontsize=7,
                    color="white" if v < np.nanmax(vals) * 0.6 else "black")
    if finite.any():
        i, j = np.unravel_index(int(np.nanargmax(vals)), vals.shape)
        ax.add_patch(plt.Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, edgecolor="red", linewidth=2.5))
        ax.set_title(f"best thrust across controllers; best {vals[i, j]:.1f} mN at "
                     f"{best.width_mm.values[j]:g} x {best.length_mm.values[i]:g} mm", fontsize=9)
    fig.colorbar(im, ax=ax, label="best mean thrust [mN]")
    return save_figure(fig, stem)


def _best_over_controllers(ds: xr.Dataset) -> tuple[xr.DataArray, xr.DataArray, xr.DataArray]:
    """Per (length, width) cell: the highest posterior-mean thrust over the other dims [N], the
    spread over draws of that design [N], and P(best) summed over the cell's designs [1]."""
    mean = ds.thrust_mean
    others = [d for d in mean.dims if d not in ("width_mm", "length_mm")]
    stacked_mean = mean.stack(_other=others) if others else mean.expand_dims(_other=[0])
    stacked_std = ds.thrust_std.stack(_other=others) if others else ds.thrust_std.expand_dims(_other=[0])
    filled = stacked_mean.fillna(-np.inf)
    at = filled.argmax("_other")
    best = stacked_mean.isel(_other=at).drop_vars(["_other", *others], errors="ignore")
    spread = stacked_std.isel(_other=at).drop_vars(["_other", *others], errors="ignore")
    best = best.where(np.isfinite(filled.max("_other")))
    p = ds.p_best.sum(others) if others else ds.p_best
    return (best.transpose("length_mm", "width_mm"), spread.transpose("length_mm", "width_mm"),
            p.transpose("length_mm", "width_mm"))


def posterior_heatmap(ds: xr.Dataset, stem: Path) -> list[Path]:
    """Two panels over (width, length): the best posterior-mean thrust across controllers with its
    spread over the draws (mean +- std) [mN], and P(best) of each geometry [%] (summed over its
    controllers); the cell of the best design of the mean boxed in red on both, the most likely
    best geometry (when another) dashed white."""
    plt = pyplot()
    best, spread, p = _best_over_controllers(ds)
    mean, std, prob = best.values * MN, spread.values * MN, p.values
    ny, nx = mean.shape
    fig, axes = plt.subplots(1, 2, figsize=(max(7.0, 2.5 + 1.5 * nx), 1.8 + 0.7 * ny), layout="constrained")
    draws = int(ds.sizes["draw"])
    panels = ((axes[0], mean, "viridis", "thrust [mN]", "posterior mean +- std, best controller"),
              (axes[1], prob * 100, "magma", "P(best) [%]", f"P(best) over {draws} draws, summed over controllers"))
    for ax, vals, cmap, label, title in panels:
        im = ax.imshow(vals, origin="lower", cmap=cmap, aspect="auto",
                       **({"vmin": 0.0, "vmax": 100.0} if cmap == "magma" else {}))
        ax.set_xticks(range(nx), [f"{v:g}" for v in best.width_mm.values])
        ax.set_yticks(range(ny), [f"{v:g}" for v in best.length_mm.values])
        ax.set_xlabel("width [mm]")
        ax.set_ylabel("length [mm]")
        ax.set_title(title, fontsize=8)
        fig.colorbar(im, ax=ax, label=label)
    finite = np.isfinite(mean)
    for (i, j), v in np.ndenumerate(mean):
        if finite[i, j]:
            axes[0].text(j, i, f"{v:.1f}\n+-{std[i, j]:.1f}", ha="center", va="center", fontsize=6,
                         color="white" if v < np.nanmax(mean) * 0.6 else "black")
        axes[1].text(j, i, f"{prob[i, j] * 100:.0f}", ha="center", va="center", fontsize=7,
                     color="white" if prob[i, j] < 0.6 else "black")
    if finite.any():
        i, j = np.unravel_index(int(np.nanargmax(mean)), mean.shape)
        for ax in axes:
            ax.add_patch(plt.Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, edgecolor="red", linewidth=2.5))
        k, m = np.unravel_index(int(np.argmax(prob)), prob.shape)
        if (k, m) != (i, j):
            axes[1].add_patch(plt.Rectangle((m - 0.5, k - 0.5), 1, 1, fill=False, edgecolor="white",
                                            linewidth=1.5, linestyle="--"))
        design_p = float(np.nanmax(np.where(ds.thrust_mean.values == np.nanmax(ds.thrust_mean.values),
                                            ds.p_best.values, -1.0)))
        fig.suptitle(f"best design of the posterior mean (red): {mean[i, j]:.1f} +- {std[i, j]:.1f} mN at "
                     f"{best.width_mm.values[j]:g} x {best.length_mm.values[i]:g} mm, the best in "
                     f"{design_p:.0%} of the draws", fontsize=9)
    return save_figure(fig, stem)


def controllers(ds: xr.Dataset, stem: Path) -> list[Path]:
    """Mean (bar), std (error bar, clipped to the min-max range) and min-max (line) of thrust per
    controller, best first."""
    plt = pyplot()
    stats = controller_stats(ds)
    n = len(stats)
    fig, ax = plt.subplots(figsize=(max(4.0, 0.6 * n + 2), 4))
    x = np.arange(n)
    mean = np.array([s["mean_N"] for s in stats]) * MN
    std = np.array([s["std_N"] for s in stats]) * MN
    lo = np.array([s["min_N"] for s in stats]) * MN
    hi = np.array([s["max_N"] for s in stats]) * MN
    colors = ["tab:green" if i == 0 else "tab:red" if i == n - 1 and n > 1 else "tab:blue" for i in range(n)]
    # the std whisker stops at the data's min and max: a mean +- std below the smallest thrust
    # (e.g. below 0 for a controller whose thrust is never negative) is not a value that occurs
    err = np.stack([np.minimum(std, mean - lo), np.minimum(std, hi - mean)]).clip(min=0.0)
    ax.bar(x, mean, yerr=err, color=colors, alpha=0.8, capsize=3,
           label="mean +- std across geometries (within min - max)")
    ax.vlines(x, lo, hi, color="black", linewidth=0.8, label="min - max")
    ax.set_xticks(x, [s["label"] for s in stats], rotation=60, ha="right", fontsize=8)
    ax.set_xlabel("controller [rise, fall, hold] s")
    ax.set_ylabel("mean thrust [mN]")
    title = f"best {stats[0]['label']} ({mean[0]:.2f} mN)"
    if n > 1:
        title += f", worst {stats[-1]['label']} ({mean[-1]:.2f} mN)"
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    return save_figure(fig, stem)


def parameters(ds: xr.Dataset, stem: Path) -> list[Path]:
    """Thrust against each swept parameter: best and mean over the other dims, min-max band."""
    ds = design_view(ds)
    plt = pyplot()
    dims = [d for d in ds.mean_thrust.dims]
    fig, axes = plt.subplots(1, len(dims), figsize=(3.0 * len(dims), 3.0), squeeze=False, sharey=True)
    for ax, dim in zip(axes[0], dims):
        others = [d for d in dims if d != dim]
        da = ds.mean_thrust * MN
        red = (lambda f: getattr(da, f)(others)) if others else (lambda f: da)
        values = ds[dim].values
        x = np.arange(len(values)) if values.dtype.kind in "US" else values
        ax.fill_between(x, red("min").values, red("max").values, alpha=0.2, label="min - max")
        ax.plot(x, red("max").values, "o-", label="best")
        ax.plot(x, red("mean").values, "s--", label="mean")
        if values.dtype.kind in "US":
            ax.set_xticks(x, values.tolist())
        ax.set_xlabel(PARAMETERS[dim].label if dim in PARAMETERS else dim)
    axes[0][0].set_ylabel("mean thrust [mN]")
    axes[0][0].legend(fontsize=7)
    return save_figure(fig, stem)


#: The sweep's figures, (file stem, drawing function), in the order their files are listed.
FIGURES = (("heatmap", heatmap), ("controllers", controllers), ("parameters", parameters))
#: The order the workers take them in: the dearest first (parameters 0.59 s, heat map 0.51 s,
#: controllers 0.37 s on the paper grid), so that two workers finish about together.
_DEAREST_FIRST = (2, 0, 1)


def all_figures(ds: xr.Dataset, folder: str | Path) -> list[Path]:
    """Every figure of the sweep into ``folder`` (``FIGURES``), one after another; their paths."""
    folder = Path(folder)
    paths = []
    for name, fn in FIGURES:
        paths += fn(ds, folder / name)
    return paths


#: A worker's input, (dataset, folder): set by ``_start_worker`` from the initializer's arguments,
#: which a forked worker inherits (nothing is pickled but the figures' indices and paths).
_JOB: tuple[xr.Dataset, Path] | None = None


def _ended(signum: int, frame) -> None:
    """A worker's SIGTERM (its parent died, or the pool ends it): unwind, so that the atomic write
    under way removes its temporary file (``io.atomic_path``), then exit (``_draw``)."""
    raise SystemExit(128 + signum)


def _start_worker(ds: xr.Dataset, folder: Path, parent_pid: int) -> None:
    """A worker's initializer: keep its input; ignore Ctrl-C (the parent lets running figures
    finish, so that no half-written file is left, and stops the rest); end with its parent
    (``sidecar.end_with_parent``: a killed parent would leave it blocked on its queue for ever),
    cleanly (``_ended``)."""
    global _JOB
    from featherstar.sidecar import end_with_parent

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _ended)
    end_with_parent(parent_pid)
    _JOB = (ds, folder)


def _draw(index: int) -> list[Path]:
    """A worker's job: figure ``FIGURES[index]`` of its ``_JOB``."""
    if _JOB is None:
        raise RuntimeError("_draw runs in a worker started by FigureJobs")
    ds, folder = _JOB
    name, fn = FIGURES[index]
    try:
        return fn(ds, folder / name)
    except SystemExit as exc:  # SIGTERM mid-figure, its temporary file removed: exit, do not take the next job
        os._exit(exc.code if isinstance(exc.code, int) else 143)


def figure_workers() -> int:
    """How many worker processes draw the figures: one per core this process may use, at most one
    per figure; 1 (drawn in this process) unless this is Linux, whose fork is safe here, and
    matplotlib draws on Agg (a session's GUI backend is not forked)."""
    from featherstar.sidecar import fork_available, usable_cores

    if not fork_available():
        return 1
    if "matplotlib" in sys.modules and sys.modules["matplotlib"].get_backend().lower() != "agg":
        return 1
    return max(1, min(usable_cores(), len(FIGURES)))


class FigureJobs:
    """The sweep's figures drawn in forked worker processes while this process goes on (it writes
    the netCDF file meanwhile); ``result()`` waits for them and returns the paths in ``FIGURES``
    order, as ``all_figures`` does.

    The workers are forked once matplotlib is imported here, so they share its import and the
    Dataset. They draw with matplotlib only, never numba or HDF5: forking after numba's threads
    started is safe for that (``warmup`` compiles in spawned processes, where it would not be).
    Each writes its files atomically; a worker's error (a full disk: ``OutputError``) is raised
    by ``result()``, and a worker that dies raises ``BrokenProcessPool`` there instead of hanging.
    With one worker (``figure_workers``) nothing is forked and ``result()`` draws them here.
    Use as a context manager: on an error or Ctrl-C the figures being drawn finish and the others
    are cancelled.
    """

    def __init__(self, ds: xr.Dataset, folder: str | Path, workers: int | None = None) -> None:
        self._ds, self._folder = ds, Path(folder)
        self._workers = figure_workers() if workers is None else max(1, int(workers))
        self._pool: ProcessPoolExecutor | None = None
        self._futures: list[Future] = []
        if self._workers > 1:
            pyplot()  # imported once, before the fork: the workers inherit it
            self._pool = ProcessPoolExecutor(self._workers, mp_context=multiprocessing.get_context("fork"),
                                             initializer=_start_worker, initargs=(ds, self._folder, os.getpid()))
            with warnings.catch_warnings():
                # Python >= 3.12 warns of fork in a process with threads (numba's); see above.
                warnings.filterwarnings("ignore", message=".*fork.*", category=DeprecationWarning)
                self._futures = [self._pool.submit(_draw, index) for index in _DEAREST_FIRST]

    def result(self) -> list[Path]:
        """The figures' paths (``FIGURES`` order), once every one is written."""
        if self._pool is None:
            return all_figures(self._ds, self._folder)
        drawn = {index: future.result() for index, future in zip(_DEAREST_FIRST, self._futures)}
        self._pool.shutdown()
        self._pool = None
        return [path for index in range(len(FIGURES)) for path in drawn[index]]

    def __enter__(self) -> "FigureJobs":
        return self

    def __exit__(self, *exc) -> None:
        if self._pool is not None:  # an error or Ctrl-C before result(): cancel what has not started
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
