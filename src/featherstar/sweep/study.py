"""A design study as one call: run a sweep (or, for a model file with a posterior, the posterior
sweep), then build its Dataset. ``featherstar sweep``, ``featherstar optimize --compare paper``
and the report's design-study section all run it so; the posterior flags are checked once here
(``posterior_choice``), before anything runs.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Sequence

from featherstar.sweep.config import SweepSpec
from featherstar.sweep.defaults import DEFAULT_CHUNK_SIZE, DEFAULT_DRAWS, DEFAULT_SEED
from featherstar.sweep.runner import ProgressCallback, SweepRun
from featherstar.sweep.store import ResultStore

if TYPE_CHECKING:
    import xarray as xr

    from featherstar.sweep.posterior import PosteriorRun


@dataclasses.dataclass(frozen=True)
class PosteriorChoice:
    """Which posterior draws a study simulates: ``draws`` asked for, the selection's ``seed`` and the
    0-based ``rows`` of the model file's posterior that were chosen (``posterior.select_draws``)."""

    draws: int
    seed: int
    rows: tuple[int, ...]


def posterior_choice(model, names: Sequence[str], fixed: Sequence[str] = (), draws: int | None = None,
                     seed: int | None = None) -> PosteriorChoice | None:
    """The checked posterior flags: None when ``model`` holds no posterior (refusing ``draws`` or
    ``seed``, which would then mean nothing); else the draws to run, after checking that the
    posterior names no parameter the study sweeps (``names``) or fixes (``fixed``) and that every
    sample is in its key's range (``posterior.check_posterior``). ValueError naming the flag."""
    if model is None or model.posterior is None:
        if draws is not None or seed is not None:
            flag = "--posterior-draws" if draws is not None else "--posterior-seed"
            where = "no --model-file" if model is None else f"model file {model.path!r} without one"
            raise ValueError(f"{flag} needs a --model-file with a [posterior] table (samples to draw from), got "
                             f"{where}")
        return None
    from featherstar.sweep.posterior import check_posterior, select_draws

    check_posterior(model, names, fixed)
    count = DEFAULT_DRAWS if draws is None else int(draws)
    seed = DEFAULT_SEED if seed is None else int(seed)
    return PosteriorChoice(count, seed, tuple(int(r) for r in select_draws(len(model.posterior), count, seed)))


@dataclasses.dataclass(frozen=True)
class Study:
    """A study that ran: its ``spec``, the counts (``run``; for a posterior study over every
    (design, draw) pair) and the posterior sweep (``posterior``) or None."""

    spec: SweepSpec
    run: SweepRun
    posterior: PosteriorRun | None = None

    def dataset(self, store: ResultStore) -> xr.Dataset:
        """The study's Dataset from ``store`` (with a ``draw`` dimension for a posterior study)."""
        if self.posterior is None:
            from featherstar.sweep.dataset import build_dataset

            return build_dataset(self.spec, store, self.run.keys)
        from featherstar.sweep.posterior import build_posterior_dataset

        return build_posterior_dataset(self.posterior, store)


def run_study(spec: SweepSpec, store: ResultStore, posterior: PosteriorChoice | None = None, *,
              chunk_size: int = DEFAULT_CHUNK_SIZE, scheduler: str | None = None,
              progress: ProgressCallback | None = None, scheduler_timeout: float = 10.0) -> Study:
    """Simulate what ``store`` lacks of ``spec`` (under ``posterior``'s draws when given; the spec's
    model then holds the posterior) and return the Study (``Study.dataset`` builds its Dataset)."""
    if posterior is None:
        from featherstar.sweep.runner import run_sweep

        return Study(spec, run_sweep(spec, store, chunk_size=chunk_size, scheduler=scheduler, progress=progress,
                                     scheduler_timeout=scheduler_timeout))
    from featherstar.sweep.posterior import run_posterior_sweep

    prun = run_posterior_sweep(spec, store, posterior.draws, posterior.seed, chunk_size=chunk_size,
                               scheduler=scheduler, progress=progress, scheduler_timeout=scheduler_timeout)
    return Study(spec, prun.run, prun)
