"""CMA-ES over the design space, one generation per ``simulate`` batch, backed by the store.

CMA-ES (Hansen's ``cma`` package) suits this problem: a handful of continuous parameters, a
noisy-looking, multi-modal but cheap-to-batch objective, bounds handled by the library's
boundary transformation. Each generation (``popsize`` candidates) is one batch through the
store (``objective.evaluate``). The search is seeded (same seed, same designs, all taken from
the store on a rerun).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from typing import Any, Callable, Sequence

import numpy as np

from featherstar.optimize.defaults import DEFAULT_EVALUATIONS, DEFAULT_POPSIZE, DEFAULT_SIGMA0
from featherstar.optimize.objective import Constraints, evaluate, evaluate_draws, score, score_draws
from featherstar.optimize.space import SearchSpace
from featherstar.sweep.options import SweepOptions
from featherstar.sweep.store import ResultStore

log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class OptimizeResult:
    """Outcome of a search.

    Attributes:
        best: edge-unit values of the best feasible design, with ``mean_thrust_N``, ``periodic``,
            ``reach`` and ``feasible``; under a posterior ``mean_thrust_N`` is the mean over the
            draws, with ``thrust_std_N``, ``thrust_min_N`` and ``draws`` (``periodic``: under every
            draw; ``reach``: the least).
        evaluations: candidates evaluated; computed: of which simulated (the rest from the store).
        generations: CMA-ES iterations.
        history: per generation, the best feasible thrust so far [N].
        elapsed_s: wall time [s]; stop: why cma stopped.
    """

    best: dict[str, Any]
    evaluations: int
    computed: int
    generations: int
    history: tuple[float, ...]
    elapsed_s: float
    stop: str


def check_settings(evaluations: int, popsize: int, seed: int, sigma0: float) -> None:
    """ValueError naming the setting and its value unless the search settings are usable."""
    if isinstance(popsize, bool) or not isinstance(popsize, int) or popsize < 2:
        raise ValueError(f"population size must be an integer >= 2, got {popsize!r}")
    if isinstance(evaluations, bool) or not isinstance(evaluations, int) or evaluations < popsize:
        raise ValueError(f"evaluation budget must be an integer >= the population size {popsize}, "
                         f"got {evaluations!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 1:
        raise ValueError(f"seed must be an integer >= 1, got {seed!r}")
    if not 0 < sigma0 <= 0.5:
        raise ValueError(f"sigma0 must be in (0, 0.5], got {sigma0!r}")


def optimize(space: SearchSpace, options: SweepOptions, store: ResultStore, evaluations: int = DEFAULT_EVALUATIONS,
             popsize: int = DEFAULT_POPSIZE, seed: int = 1, x0: dict[str, Any] | None = None,
             sigma0: float = DEFAULT_SIGMA0, constraints: Constraints = Constraints(),
             progress: Callable[[int, int], None] | None = None,
             draws: Sequence[SweepOptions] | None = None) -> OptimizeResult:
    """Maximise mean thrust over ``space`` with CMA-ES (its expectation under ``draws``).

    Args:
        space: optimised parameters and bounds; the rest take ``options.defaults()``.
        options: how each design is simulated (cycles, servo, ...).
        store: result store (looked up first, filled with every new design).
        evaluations: budget of candidate designs (>= popsize).
        popsize: candidates per generation (one simulate batch), >= 2.
        seed: random seed of CMA-ES (>= 1).
        x0: start point (edge units) or None for the centre of the bounds.
        sigma0: initial step on the unit cube, in (0, 0.5].
        constraints: hardware constraints (only with a servo model).
        progress: called as progress(evaluated, budget) after each generation.
        draws: one SweepOptions per posterior draw (``options`` with each draw's model), or None:
            every candidate runs under each and scores by its thrust averaged over them
            (``objective.score_draws``); ``evaluations`` counts candidates, not simulations.
    """
    import cma

    check_settings(evaluations, popsize, seed, sigma0)
    t0 = time.perf_counter()
    start = space.encode(x0) if x0 is not None else np.full(space.dimension, 0.5)
    es = cma.CMAEvolutionStrategy(start.tolist(), sigma0, {
        "bounds": [0.0, 1.0], "popsize": popsize, "seed": seed, "verbose": -9,
    })
    base = options.defaults()
    best: dict[str, Any] | None = None
    best_score = math.inf
    evaluated = computed = 0
    history = []
    while not es.stop() and evaluated + popsize <= evaluations:
        xs = es.ask()
        points = [base | space.decode(x) for x in xs]
        if draws is None:
            rows, n_new = evaluate(points, options, store)
            scores = [score(r, options, constraints) for r in rows]
        else:
            per_point, n_new = evaluate_draws(points, draws, store)
            scores = [score_draws(r, draws, constraints) for r in per_point]
        es.tell(xs, scores)
        evaluated += len(xs)
        computed += n_new
        for i, (p, s) in enumerate(zip(points, scores)):
            if s < best_score:
                best_score = s
                best = {k: p[k] for k in space.names} | {k: v for k, v in p.items() if k not in space.names}
                best |= _summary(rows[i], options, constraints) if draws is None else \
                    _summary_draws(per_point[i], draws, constraints)
        history.append(best["mean_thrust_N"] if best and best["feasible"] else math.nan)
        log.debug("generation %d: best %.5f N (%d evaluated, %d simulated)", len(history),
                 best["mean_thrust_N"] if best else math.nan, evaluated, computed)
        if progress:
            progress(evaluated, evaluations)
    stop = ", ".join(f"{k}={v}" for k, v in es.stop().items()) or f"budget of {evaluations} evaluations"
    log.info("CMA-ES: %d designs (%d simulated), best %.5f N; stop: %s", evaluated, computed,
             best["mean_thrust_N"] if best else math.nan, stop)
    return OptimizeResult(best=best or {}, evaluations=evaluated, computed=computed, generations=len(history),
                          history=tuple(history), elapsed_s=time.perf_counter() - t0, stop=stop)


def _summary(row: dict[str, Any], options: SweepOptions, constraints: Constraints) -> dict[str, Any]:
    ok = row["status"] == "ok" and math.isfinite(row["mean_thrust"])  # a diverged design never is
    return {"mean_thrust_N": row["mean_thrust"], "periodic": bool(row["periodic"]), "reach": row["reach"],
            "feasible": ok and constraints.violation(row, options) == 0.0}


def _summary_draws(rows: Sequence[dict[str, Any]], draws: Sequence[SweepOptions],
                   constraints: Constraints) -> dict[str, Any]:
    thrust = np.array([r["mean_thrust"] for r in rows], float)
    ok = all(r["status"] == "ok" for r in rows) and bool(np.isfinite(thrust).all())
    return {"mean_thrust_N": float(thrust.mean()), "thrust_std_N": float(thrust.std(ddof=1)) if len(rows) > 1 else 0.0,
            "thrust_min_N": float(thrust.min()), "draws": len(rows),
            "periodic": all(bool(r["periodic"]) for r in rows), "reach": min(r["reach"] for r in rows),
            "feasible": ok and all(constraints.violation(r, o) == 0.0 for r, o in zip(rows, draws))}
