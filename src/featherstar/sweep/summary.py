"""The sweep command's last step: its outputs written (``outputs.write_outputs``), then what the
command prints of the Dataset (best design, controller ranking, the posterior's ranking, the
suggestions), as plain data.

A plain function of picklable arguments, so that ``featherstar sweep`` can run it in a helper
process (``featherstar.sidecar``) that imported xarray, h5netcdf and matplotlib while the sweep
simulated: :func:`prepare_steps` lists those imports, in the order the step needs them.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path
from typing import Any, Callable

from featherstar.sweep.study import Study


@dataclasses.dataclass(frozen=True)
class SweepSummary:
    """What ``featherstar sweep`` reports after its outputs are written: the ``files`` written
    (or kept, ``reused``), the ``best`` design, the controller ``ranking``, the ``posterior``
    ranking (``posterior.uncertain_ranking``; None without a posterior) and the ``suggest``ions
    (None unless asked for)."""

    files: tuple[Path, ...]
    reused: bool
    best: dict[str, Any]
    ranking: list[dict[str, Any]]
    posterior: dict[str, Any] | None
    suggest: dict[str, Any] | None


def write_and_summarise(study: Study, store_path: Path, out: Path, figures: bool, history: str,
                        suggest_top: int | None = None, controllers: int = 1) -> SweepSummary:
    """Write ``study``'s outputs in ``out`` from the store at ``store_path`` (its own connection,
    so that it may run in another process) and summarise its Dataset; ``suggest_top``: the K of
    ``--suggest`` (None: no suggestions), ``controllers``: top controllers per suggested geometry."""
    from featherstar.sweep.analysis import best_design, controller_stats, design_view
    from featherstar.sweep.outputs import write_outputs
    from featherstar.sweep.store import ResultStore

    with ResultStore(store_path) as store:
        ds, files, reused = write_outputs(study, store, out, figures, history=history)
    posterior = None
    if study.posterior is not None:
        from featherstar.sweep.posterior import uncertain_ranking

        posterior = uncertain_ranking(ds)
    suggestions = None
    if suggest_top is not None:
        from featherstar.sweep.suggest import suggest

        suggestions = suggest(design_view(ds), suggest_top, controllers)
    return SweepSummary(tuple(files), reused, best_design(ds), controller_stats(ds), posterior, suggestions)


def _hide_dask() -> None:
    """dask hidden in this process (``extras.hide_unused``)."""
    from featherstar.extras import hide_unused

    hide_unused()


def _import_dataset() -> None:
    """xarray and the Dataset's modules, and one Variable made (xarray's checks of other array
    types run at the first)."""
    import numpy as np
    import xarray as xr

    import featherstar.sweep.analysis  # noqa: F401
    import featherstar.sweep.dataset  # noqa: F401

    xr.Variable("x", np.zeros(1))


def _import_figures() -> None:
    """matplotlib (Agg) and the sweep's figures."""
    from featherstar.figures import pyplot

    import featherstar.sweep.figures  # noqa: F401

    pyplot()


def helper_worthwhile(figures: bool, own_process: bool) -> bool:
    """Whether to write the outputs in a helper (``featherstar.sidecar``): for a command that is
    its process's whole work (``own_process``: the console script, not a call from Python), where
    a helper is useful (``sidecar_useful``) and the outputs' imports are still to do. A notebook,
    a test or a second run in one process would gain nothing: its imports are done, or a helper
    forked from it would do them again each time, against the simulation."""
    from featherstar.sidecar import sidecar_useful

    needed = ("xarray", "h5netcdf", *(("matplotlib.pyplot",) if figures else ()))
    return own_process and sidecar_useful() and any(name not in sys.modules for name in needed)


def prepare_steps(figures: bool) -> tuple[Callable[[], None], ...]:
    """What a helper process does before :func:`write_and_summarise`: dask hidden, which the
    outputs never use (``extras.hide_unused``; the command has hidden it already unless it runs
    on a scheduler), then the imports the step needs, in the order it needs them (the figures'
    only when they are drawn)."""
    from featherstar.netcdf import import_writer

    return (_hide_dask, _import_dataset, import_writer, *((_import_figures,) if figures else ()))
