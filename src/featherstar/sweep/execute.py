"""Simulate one chunk of designs as one batch and reduce each to a store row.

This is the unit of work of every executor (local cores, Dask workers): a plain function of
picklable inputs. A chunk runs as one batch (the kernel runs its designs in parallel on all
cores) through ``simulate_figures``: the per-design figures of ``simulate`` without building its
Dataset of every sample, which the rows do not keep; if the batch raises SimulationDiverged,
its halves are rerun as batches, down to the designs that diverge alone, so that only those are
marked ``"diverged"`` (with NaN results, stored too: a rerun does not retry them).
"""

from __future__ import annotations

import dataclasses
import logging
import math
from typing import Any, Sequence

import numpy as np

from featherstar.errors import SimulationDiverged
from featherstar.feather import MODEL_VERSION, FeatherParams, SimulationOptions
from featherstar.feather.simulate import simulate_figures
from featherstar.stroke import Stroke
from featherstar.sweep.schema import PER_CYCLE, RESULTS

log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class Task:
    """One design to simulate, built and keyed once: its row key (``schema.row_key``), edge-unit
    values, and the simulator's objects."""

    key: str
    params: dict[str, Any]
    feather: FeatherParams
    stroke: Stroke


def _rows(tasks: Sequence[Task], options: SimulationOptions) -> list[dict]:
    fig = simulate_figures([t.feather for t in tasks], [t.stroke for t in tasks], options)
    rows = []
    for i, t in enumerate(tasks):
        amp = t.stroke.amplitude
        results = dict(
            mean_thrust=float(fig["mean_thrust"][i]), periodic=bool(fig["periodic"][i]),
            peak_force=float(fig["peak_force"][i]), peak_thrust=float(fig["peak_thrust"][i]),
            servo_power=float(fig["mean_servo_power"][i]), peak_torque=float(fig["peak_torque"][i]),
            reach=float(fig["peak_angle"][i] / amp) if amp > 0 else 1.0,
        )
        rows.append(_row(t, "ok", results, fig["cycle_mean_thrust"][i].astype(float)))
    return rows


def _row(task: Task, status: str, results: dict[str, Any], per_cycle: np.ndarray) -> dict:
    """A store row: the task's key and values, ``status``, RESULTS (by name) and PER_CYCLE."""
    return dict(key=task.key, model_version=MODEL_VERSION, params=task.params, status=status,
                **{c.name: results[c.name] for c in RESULTS}, **{PER_CYCLE.name: per_cycle})


def _diverged(task: Task, cycles: int) -> dict:
    results = {c.name: False if c.dtype == "bool" else math.nan for c in RESULTS}
    return _row(task, "diverged", results, np.full(cycles, math.nan))


def simulate_chunk(tasks: Sequence[Task], options: SimulationOptions) -> list[dict]:
    """Store rows of ``tasks``, in order: one ``simulate`` batch; after a divergence its halves,
    each again as one batch, down to the designs that diverge alone (stored as diverged).

    Halving finds a few diverged designs of a chunk in O(log n) batches, where rerunning the chunk
    one design at a time lost the lanes and the threads for all of them."""
    try:
        return _rows(tasks, options)
    except SimulationDiverged as exc:
        if len(tasks) == 1:
            log.warning("design %s diverged: %s", tasks[0].params, exc)
            return [_diverged(tasks[0], options.cycles)]
        log.warning("a design of a chunk of %d diverged; rerunning its halves", len(tasks))
    half = len(tasks) // 2
    return simulate_chunk(tasks[:half], options) + simulate_chunk(tasks[half:], options)
