"""Evaluate a batch of candidate designs through the store, and score them for the optimiser.

A batch (one CMA-ES generation) is looked up in the result store by row key (each design built
and keyed once); the missing designs run as one ``simulate`` batch
(``featherstar.sweep.execute.simulate_chunk``) and are stored at once, so a rerun of the same
seeded search computes nothing.

Score (minimised) = -mean_thrust [N] + PENALTY_N * violation. Hardware constraints apply when the
servo model is on: the root must reach at least ``min_reach`` of the commanded amplitude (the
servo keeps up with the stroke), and the largest root torque must stay within the servo's stall
torque. Violation is the relative shortfall (``min_reach - reach``) plus the relative torque
excess; a diverged design scores PENALTY_N (worse than any feasible design).

Under a posterior (``evaluate_draws``, ``score_draws``) each candidate runs once per draw (the
options of each draw's model), all draws of a generation in one batch: the score is minus the
thrust averaged over the draws (the expected thrust) plus the penalty of the worst draw's
violation, and a design that diverges under any draw scores PENALTY_N.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Sequence

from featherstar.feather import SimulationOptions
from featherstar.sweep.execute import Task, simulate_chunk
from featherstar.sweep.options import SweepOptions, design_objects
from featherstar.sweep.schema import row_key
from featherstar.sweep.store import ResultStore

#: Penalty per unit of relative constraint violation [N]: 1 N is ~30x the best thrusts (~30 mN),
#: so any violation outweighs any thrust gain and CMA-ES is pushed back into the feasible set.
PENALTY_N = 1.0


@dataclasses.dataclass(frozen=True)
class Constraints:
    """Hardware constraints, active only when the sweep options have a servo model.

    Attributes:
        min_reach: smallest accepted ratio of the largest root angle (last cycle) to the commanded
            amplitude, in (0, 1]. 0.95 by default.
    """

    min_reach: float = 0.95

    def __post_init__(self) -> None:
        if not 0 < self.min_reach <= 1:
            raise ValueError(f"minimum servo reach must be in (0, 1], got {self.min_reach!r}")

    def violation(self, row: dict[str, Any], options: SweepOptions) -> float:
        """Relative violation of the constraints by a stored row (0 when feasible)."""
        if options.servo is None:
            return 0.0
        v = max(0.0, self.min_reach - row["reach"])
        v += max(0.0, row["peak_torque"] / options.servo.stall_torque - 1.0)
        return v


def feasible(ds, options: SweepOptions, constraints: Constraints):
    """Boolean DataArray: the designs of a sweep Dataset that meet ``constraints``.

    The same test as ``Constraints.violation(row, options) == 0`` on the Dataset's ``reach`` and
    ``peak_torque``; every finite design is feasible without a servo model. Diverged designs
    (NaN) are never feasible.
    """
    ok = ds.mean_thrust.notnull()
    if options.servo is None:
        return ok
    return ok & (ds.reach >= constraints.min_reach) & (ds.peak_torque <= options.servo.stall_torque)


def evaluate(points: list[dict[str, Any]], options: SweepOptions, store: ResultStore) -> tuple[list[dict], int]:
    """Stored rows for edge-unit ``points`` (full parameter sets), computing the missing in one batch.

    Returns (rows in the order of ``points``, how many were simulated).
    """
    return _evaluate_pairs([(values, options) for values in points], store)


def evaluate_draws(points: list[dict[str, Any]], draws: Sequence[SweepOptions],
                   store: ResultStore) -> tuple[list[list[dict]], int]:
    """``evaluate`` under each of ``draws`` (one SweepOptions per posterior draw), all in one batch
    per options: (for each point, its rows in the order of ``draws``; how many were simulated)."""
    pairs = [(values, opts) for values in points for opts in draws]
    rows, computed = _evaluate_pairs(pairs, store)
    k = len(draws)
    return [rows[i * k:(i + 1) * k] for i in range(len(points))], computed


def _evaluate_pairs(pairs: list[tuple[dict[str, Any], SweepOptions]], store: ResultStore) -> tuple[list[dict], int]:
    """Stored rows of (edge-unit values, options) pairs, computing the missing ones; see evaluate."""
    tasks: list[Task] = []
    opts_of: list[SimulationOptions] = []
    for values, options in pairs:
        feather, stroke, opts = design_objects(values, options)
        tasks.append(Task(row_key(feather, stroke, opts), values, feather, stroke))
        opts_of.append(opts)
    have = store.get_many([t.key for t in tasks])
    missing: dict[SimulationOptions, dict[str, Task]] = {}
    for t, o in zip(tasks, opts_of):
        if t.key not in have:
            missing.setdefault(o, {})[t.key] = t
    computed = 0
    for opts, group in missing.items():
        rows = simulate_chunk(list(group.values()), opts)
        store.put_many(rows)
        have.update({r["key"]: r for r in rows})
        computed += len(rows)
    return [have[t.key] for t in tasks], computed


def score(row: dict[str, Any], options: SweepOptions, constraints: Constraints) -> float:
    """The value CMA-ES minimises (see the module docstring) [N]."""
    if row["status"] != "ok" or not math.isfinite(row["mean_thrust"]):
        return PENALTY_N
    return -row["mean_thrust"] + PENALTY_N * constraints.violation(row, options)


def score_draws(rows: Sequence[dict[str, Any]], draws: Sequence[SweepOptions], constraints: Constraints) -> float:
    """The value CMA-ES minimises under a posterior: minus the mean thrust over the draws' ``rows``
    plus PENALTY_N times the worst draw's violation; PENALTY_N if any draw diverged [N]."""
    if any(r["status"] != "ok" or not math.isfinite(r["mean_thrust"]) for r in rows):
        return PENALTY_N
    worst = max(constraints.violation(r, o) for r, o in zip(rows, draws))
    return -sum(r["mean_thrust"] for r in rows) / len(rows) + PENALTY_N * worst
