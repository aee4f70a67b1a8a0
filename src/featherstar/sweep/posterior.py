"""Design under uncertainty: a sweep run once per posterior draw of a model file.

A model file's ``[posterior]`` table (``featherstar.model``: ``names``, feather keys such as
``modulus_gpa`` or ``drag_scale``; ``samples``, one row per draw, in the keys' units) describes what
a calibration left uncertain. ``run_posterior_sweep`` simulates the grid under K of its rows
(``select_draws``: a seeded, evenly spread subset, all rows when there are fewer), each as the
model with that row's values (``draw_model``). Every (design, draw) pair is one design of the
store, keyed by its FeatherParams (which hold the draw's values), so a killed run resumes, a rerun
reuses everything, and two rows of equal values share their simulations. All pairs run as one
stream (``featherstar.sweep.runner``): a chunk holds pairs of several draws.

``build_posterior_dataset`` stacks the per-draw Datasets along a ``draw`` dimension (every result
of ``schema.RESULTS``, ``cycle_mean_thrust`` and ``diverged``; the draws' parameter values as
``(draw,)`` coordinates named by their keys) and adds the summaries over draws:
``thrust_mean`` and ``thrust_std`` [N] of ``mean_thrust``, ``p_best`` (the fraction of draws in
which the design has the grid's highest thrust, ties split) and ``rank_mean`` (1 = best).
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from featherstar.sweep.config import SweepSpec
from featherstar.sweep.defaults import DEFAULT_CHUNK_SIZE, DEFAULT_DRAWS, DEFAULT_SEED
from featherstar.sweep.runner import ProgressCallback, SweepRun, run_sweep
from featherstar.sweep.store import ResultStore

if TYPE_CHECKING:
    import xarray as xr

    from featherstar.model.modelfile import Model

#: The ranking is called robust when the best design of the posterior mean is the best in at least
#: this fraction of the draws ...
ROBUST_P = 0.9
#: ... and the draws are enough to tell: the 95 % Wilson interval of that fraction lies above 0.5
#: (best more often than not). Agreeing draws pass from 4 on (lower bound 0.51); 2 or 3 cannot.
ROBUST_LOWER = 0.5
#: Designs listed as most likely best (JSON, text, report).
TOP = 5


def select_draws(rows: int, draws: int, seed: int = DEFAULT_SEED) -> np.ndarray:
    """Which rows of a posterior to simulate: (min(draws, rows),) 0-based row indices, ascending.

    All rows when ``rows <= draws``; otherwise one row drawn at random (``numpy.random.default_rng
    (seed)``) from each of ``draws`` equal consecutive blocks of rows. A sampler's rows are
    autocorrelated in file order, so blocks spread the subset over the whole chain; the random pick
    inside each block avoids aliasing with any period of the chain (e.g. its walkers).
    """
    if isinstance(rows, bool) or not isinstance(rows, (int, np.integer)) or rows < 1:
        raise ValueError(f"a posterior needs at least 1 row, got {rows!r}")
    if isinstance(draws, bool) or not isinstance(draws, (int, np.integer)) or draws < 1:
        raise ValueError(f"--posterior-draws must be an integer >= 1, got {draws!r}")
    if rows <= draws:
        return np.arange(rows)
    edges = np.linspace(0, rows, draws + 1)
    lo, hi = np.ceil(edges[:-1]).astype(int), np.ceil(edges[1:]).astype(int)
    rng = np.random.default_rng(seed)
    return np.array([int(rng.integers(a, b)) for a, b in zip(lo, hi)])


def check_posterior(model: Model, grid_names: Sequence[str], fixed_names: Sequence[str] = ()) -> None:
    """Refuse a posterior the sweep could not honour, before anything runs (ValueError).

    A posterior naming a parameter the grid sweeps or fixes would be silently overridden by the
    draw (or the draw by the grid); every sample must lie in its key's physical range
    (``featherstar.model.schema.FEATHER_KEYS``), or its draw's simulations would fail mid-run.
    """
    from featherstar.model import schema

    if model.posterior is None:
        return
    where = f"model file {model.path!r}" if model.path else "model"
    clash = [n for n in model.posterior_names if n in grid_names or n in fixed_names]
    if clash:
        raise ValueError(f"{where}: its posterior varies {', '.join(clash)}, which the grid also sets; "
                         f"remove {'it' if len(clash) == 1 else 'them'} from the grid or from [posterior] names")
    for j, name in enumerate(model.posterior_names):
        key = schema.FEATHER_KEYS[name]
        column = model.posterior[:, j]
        bad = np.flatnonzero((column < key.low) | (column > key.high))
        if bad.size:
            raise ValueError(f"{where}: posterior.samples row {bad[0] + 1}: {name} must be in "
                             f"[{key.low:g}, {key.high:g}], got {column[bad[0]]!r}")


def draw_model(model: Model, row: int) -> Model:
    """``model`` with the posterior's row ``row`` (0-based) as its feather values and no posterior."""
    from featherstar.model.provenance import Provenance

    if model.posterior is None:
        raise ValueError("the model has no posterior to draw from")
    if not 0 <= row < len(model.posterior):
        raise ValueError(f"posterior row must be in [0, {len(model.posterior) - 1}], got {row!r}")
    feather = dict(model.feather)
    for name, value in zip(model.posterior_names, model.posterior[row]):
        feather[name] = (float(value), Provenance("fitted", note=f"posterior row {row + 1}"))
    return dataclasses.replace(model, feather=feather, posterior_names=(), posterior=None)


def draw_specs(spec: SweepSpec, model: Model, rows: Sequence[int]) -> tuple[SweepSpec, ...]:
    """One sweep per posterior row: ``spec`` with its model replaced by the row's ``draw_model``."""
    return tuple(dataclasses.replace(spec, options=dataclasses.replace(spec.options, model=draw_model(model, r)))
                 for r in rows)


@dataclasses.dataclass(frozen=True)
class PosteriorRun:
    """What a posterior sweep did.

    Attributes:
        run: the counts over every (design, draw) pair (``run.keys``: draw after draw).
        rows: (draws,) 0-based posterior rows simulated, ascending.
        total_rows: rows in the model file's posterior.
        seed: the seed of the selection.
        names: the posterior's columns (feather keys).
        specs: (draws,) the sweep under each draw.
    """

    run: SweepRun
    rows: tuple[int, ...]
    total_rows: int
    seed: int
    names: tuple[str, ...]
    specs: tuple[SweepSpec, ...] = dataclasses.field(repr=False)

    @property
    def draws(self) -> int:
        return len(self.rows)

    def keys(self, draw: int) -> tuple[str, ...]:
        """(designs,) row keys of draw ``draw`` (0-based position in ``rows``), in grid order."""
        size = self.specs[0].grid.size
        return self.run.keys[draw * size:(draw + 1) * size]


def run_posterior_sweep(spec: SweepSpec, store: ResultStore, draws: int = DEFAULT_DRAWS, seed: int = DEFAULT_SEED,
                        chunk_size: int = DEFAULT_CHUNK_SIZE, scheduler: str | None = None,
                        progress: ProgressCallback | None = None, scheduler_timeout: float = 10.0) -> PosteriorRun:
    """Simulate ``spec``'s grid under ``draws`` rows of its model's posterior; every pair missing
    from ``store`` is simulated and stored (as ``run_sweep``; arguments as there).

    ``spec.options.model`` must hold a posterior (``featherstar.model.Model.posterior``).
    """
    model = spec.options.model
    if model is None or model.posterior is None:
        raise ValueError("a posterior sweep needs a --model-file with a [posterior] table")
    check_posterior(model, spec.grid.names, [n for n, _ in spec.grid.fixed])
    rows = tuple(int(r) for r in select_draws(len(model.posterior), draws, seed))
    specs = draw_specs(spec, model, rows)
    run = run_sweep(specs, store, chunk_size=chunk_size, scheduler=scheduler, progress=progress,
                    scheduler_timeout=scheduler_timeout)
    return PosteriorRun(run, rows, len(model.posterior), seed, tuple(model.posterior_names), specs)


def p_best(thrust: np.ndarray) -> np.ndarray:
    """Probability of being the best design: (designs,) from (draws, designs) thrusts [N].

    In each draw the design of highest thrust scores 1; designs tied for the highest share the 1
    equally; NaN (a diverged simulation) never scores. The result is the mean score over draws,
    so it sums to the fraction of draws with a finite thrust (1 when none diverged).
    """
    t = np.asarray(thrust, float)
    if t.ndim != 2 or t.shape[0] < 1 or t.shape[1] < 1:
        raise ValueError(f"thrust must be (draws, designs) with both >= 1, got shape {t.shape}")
    finite = np.isfinite(t)
    top = np.where(finite.any(1), np.max(np.where(finite, t, -np.inf), axis=1), np.nan)
    best = finite & (t == top[:, None])
    counts = best.sum(1, keepdims=True)
    return (best / np.maximum(counts, 1)).mean(0)


def ranks(thrust: np.ndarray) -> np.ndarray:
    """Rank of each design in each draw: (draws, designs) from (draws, designs) thrusts [N].

    1 = highest thrust; tied designs take the mean of the ranks they span; NaN stays NaN (ranked
    among the finite designs only).
    """
    from scipy.stats import rankdata

    t = np.asarray(thrust, float)
    if t.ndim != 2:
        raise ValueError(f"thrust must be (draws, designs), got shape {t.shape}")
    out = np.full(t.shape, np.nan)
    for d, row in enumerate(t):
        ok = np.isfinite(row)
        if ok.any():
            out[d, ok] = rankdata(-row[ok], method="average")
    return out


def _wilson(p: float, n: int, z: float = 1.959964) -> tuple[float, float]:
    """95 % Wilson interval of a proportion ``p`` seen in ``n`` trials (the Monte-Carlo error of a
    probability estimated from n draws)."""
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def build_posterior_dataset(prun: PosteriorRun, store: ResultStore) -> xr.Dataset:
    """The posterior sweep's Dataset (module docstring): the per-draw results along ``draw`` and
    the summaries ``thrust_mean``, ``thrust_std`` [N], ``p_best`` and ``rank_mean`` [1]."""
    import xarray as xr

    from featherstar.model import schema
    from featherstar.sweep.dataset import build_dataset

    model = prun.specs[0].options.model
    names = list(prun.names)
    parts = [build_dataset(s, store, prun.keys(d)).drop_vars(names, errors="ignore")
             for d, s in enumerate(prun.specs)]
    ds = xr.concat(parts, dim="draw", data_vars="all", coords="minimal", compat="override",
                   combine_attrs="override")
    ds = ds.assign_coords(draw=("draw", np.array(prun.rows) + 1,
                                {"units": "1", "long_name": "row of the model file's posterior samples, 1-based"}))
    for name in names:
        key = schema.FEATHER_KEYS[name]
        values = [s.options.model.value(name) for s in prun.specs]
        unit = key.description.rsplit("[", 1)[1].rstrip("]") if "[" in key.description else "1"
        ds = ds.assign_coords({name: ("draw", np.array(values, float),
                                      {"units": unit, "long_name": f"{key.description} of the draw"})})
    grid_dims = [str(d) for d in ds.mean_thrust.dims if d != "draw"]
    thrust = ds.mean_thrust.transpose("draw", *grid_dims)
    flat = thrust.values.reshape(prun.draws, -1)
    shape = thrust.shape[1:]
    # Mean and spread of the deviations from the first draw: equal draws give exactly their value and 0.
    dev = flat - flat[0]
    ds["thrust_mean"] = (grid_dims, (flat[0] + dev.mean(0)).reshape(shape),
                         {"units": "N", "long_name": "mean over the posterior draws of mean_thrust"})
    ds["thrust_std"] = (grid_dims, dev.std(0).reshape(shape),
                        {"units": "N", "long_name": "standard deviation over the posterior draws of mean_thrust"})
    ds["p_best"] = (grid_dims, p_best(flat).reshape(shape),
                    {"units": "1", "long_name": "fraction of draws in which the design has the grid's highest "
                                                "mean_thrust (ties split)"})
    ds["rank_mean"] = (grid_dims, ranks(flat).mean(0).reshape(shape),
                       {"units": "1", "long_name": "mean over the draws of the design's rank by mean_thrust "
                                                   "(1 = best)"})
    ds.attrs.update({"posterior_names": ", ".join(names), "posterior_rows": prun.total_rows,
                     "posterior_draws": prun.draws, "posterior_seed": prun.seed,
                     "model_file": str(model.path) if model.path else ""})
    return ds


def uncertain_ranking(ds: xr.Dataset, top: int = TOP) -> dict[str, Any]:
    """Which designs are likely best, from a posterior sweep's Dataset.

    Returns a dict: ``draws``; ``most_likely_best`` (up to ``top`` designs of p_best > 0, most likely
    first: the swept values, ``p_best``, ``thrust_mean_N``, ``thrust_std_N``, ``rank_mean``);
    ``best_of_mean`` (the design of highest thrust_mean, same fields); ``p_best_interval`` (95 %
    Wilson interval of its p_best from ``draws`` draws: the Monte-Carlo error of the subset);
    ``expected_regret_N`` (mean over draws of the draw's best thrust minus that design's, what
    choosing it costs on average) and ``regret_fraction`` (over the draws' mean best thrust);
    ``credible_set_90`` (designs, most likely first, needed for P(best) >= 0.9); ``robust``
    (p_best of the best of the mean >= ROBUST_P, with its interval's lower end >= ROBUST_LOWER)
    and ``rule`` (that rule in words).
    """
    if "draw" not in ds.dims or "p_best" not in ds:
        raise ValueError("not a posterior sweep's Dataset: it has no draw dimension and p_best")
    grid_dims = [str(d) for d in ds.thrust_mean.dims]
    k = int(ds.sizes["draw"])
    pb = ds.p_best.values.ravel()
    mean = ds.thrust_mean.values.ravel()
    std = ds.thrust_std.values.ravel()
    rank = ds.rank_mean.values.ravel()
    thrust = ds.mean_thrust.transpose("draw", *grid_dims).values.reshape(k, -1)
    shape = ds.thrust_mean.shape

    def row(i: int) -> dict[str, Any]:
        idx = np.unravel_index(i, shape)
        out: dict[str, Any] = {d: ds[d].values[j].item() for d, j in zip(grid_dims, idx)}
        return out | {"p_best": float(pb[i]), "thrust_mean_N": float(mean[i]), "thrust_std_N": float(std[i]),
                      "rank_mean": float(rank[i])}

    order = [int(i) for i in np.argsort(-pb, kind="stable") if pb[i] > 0]
    if not np.isfinite(mean).any():
        raise ValueError("no design has a finite thrust in every draw (all diverged somewhere)")
    i_mean = int(np.nanargmax(mean))
    best_each = np.nanmax(np.where(np.isfinite(thrust), thrust, -np.inf), axis=1)
    regret = float(np.mean(best_each - thrust[:, i_mean]))
    cumulative = np.cumsum(pb[order]) if order else np.zeros(0)
    enough = int(np.searchsorted(cumulative, 0.9 - 1e-12) + 1) if cumulative.size and cumulative[-1] >= 0.9 - 1e-12 \
        else len(order)
    p = float(pb[i_mean])
    lo, hi = _wilson(p, k)
    return {
        "draws": k,
        "most_likely_best": [row(i) for i in order[:top]],
        "best_of_mean": row(i_mean),
        "p_best_interval": [lo, hi],
        "expected_regret_N": regret,
        "regret_fraction": regret / float(np.mean(best_each)) if np.mean(best_each) > 0 else math.nan,
        "credible_set_90": enough,
        "robust": bool(p >= ROBUST_P and lo >= ROBUST_LOWER),
        "rule": f"robust when the best design of the posterior mean is the best in >= {ROBUST_P:.0%} of the draws "
                f"and the draws are enough to tell (95 % interval above {ROBUST_LOWER:g})",
    }


def format_ranking(summary: dict[str, Any]) -> str:
    """Plain-text lines of ``uncertain_ranking`` (for the terminal)."""
    def design(r: dict[str, Any]) -> str:
        return ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in r.items()
                         if k not in ("p_best", "thrust_mean_N", "thrust_std_N", "rank_mean"))

    b = summary["best_of_mean"]
    lo, hi = summary["p_best_interval"]
    lines = [f"over {summary['draws']} posterior draws, most likely best:"]
    for r in summary["most_likely_best"]:
        lines.append(f"  P(best) {r['p_best']:.2f}: {design(r)}: {r['thrust_mean_N'] * 1e3:.2f} +- "
                     f"{r['thrust_std_N'] * 1e3:.2f} mN, mean rank {r['rank_mean']:.1f}")
    lines.append(f"best of the mean: {design(b)} ({b['thrust_mean_N'] * 1e3:.2f} mN), best in {b['p_best']:.0%} of "
                 f"draws (95 % interval {lo:.2f}-{hi:.2f}); expected regret {summary['expected_regret_N'] * 1e3:.2f} "
                 f"mN ({summary['regret_fraction']:.1%}); {summary['credible_set_90']} design(s) hold P(best) >= 0.9; "
                 f"ranking {'robust' if summary['robust'] else 'NOT robust'} ({summary['rule']})")
    return "\n".join(lines)
