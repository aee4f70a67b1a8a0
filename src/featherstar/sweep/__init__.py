"""The design study: sweep grids of feather and stroke designs, resumably, locally or on Dask.

>>> from featherstar.sweep import paper_spec, ResultStore, run_sweep, build_dataset
>>> spec = paper_spec()                                  # the source's 384 designs
>>> with ResultStore("sweep/store.sqlite") as store:     # doctest: +SKIP
...     run = run_sweep(spec, store)                     # computes only what the store lacks
...     ds = build_dataset(spec, store, run.keys)        # dims width_mm, length_mm, rise_s, ...

Layout: ``options`` and ``grid`` (a sweep's definition over the design layer's parameters,
``featherstar.design.parameters``), ``config`` (TOML files), ``schema`` (the row: its columns,
version and key), ``store`` (SQLite), ``execute`` (one chunk), ``runner`` and ``distributed``
(executors), ``dataset`` (assembly), ``analysis`` and ``suggest`` (rankings), ``figures``, ``cli``.
The report section is ``featherstar.report.sweep``; the optimiser (``featherstar.optimize``) builds
on this package, never the reverse.
"""

from typing import TYPE_CHECKING

from featherstar.lazy import lazy_package

if TYPE_CHECKING:
    from featherstar.sweep.config import SweepSpec, load_config, paper_spec
    from featherstar.sweep.dataset import build_dataset, load_dataset, save_dataset
    from featherstar.sweep.grid import Axis, Grid, paper_grid
    from featherstar.sweep.options import SweepOptions
    from featherstar.sweep.runner import SweepRun, run_sweep
    from featherstar.sweep.store import ResultStore

lazy_package(__name__, {
    "featherstar.sweep.config": ("SweepSpec", "load_config", "paper_spec"),
    "featherstar.sweep.dataset": ("build_dataset", "load_dataset", "save_dataset"),
    "featherstar.sweep.grid": ("Axis", "Grid", "paper_grid"),
    "featherstar.sweep.options": ("SweepOptions",),
    "featherstar.sweep.runner": ("SweepRun", "run_sweep"),
    "featherstar.sweep.store": ("ResultStore",),
})

__all__ = [
    "Axis", "Grid", "ResultStore", "SweepOptions", "SweepRun", "SweepSpec", "build_dataset", "load_config",
    "load_dataset", "paper_grid", "paper_spec", "run_sweep", "save_dataset",
]
