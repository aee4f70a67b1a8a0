"""Fit model parameters to measurements: coarse scan, weighted least squares, covariance and
identifiability.

Objective: r_i = (predicted_i - measured_i) / sigma_i over the observation vector of
``observations.layout``: blocks of cycle-mean thrust (for rig files the mean over the measured
samples' phases, ``predict``), and, when chosen (``use``), the rig's phase profile, feather shapes
and tip angles over time (each series' stroke start profiled out, ``predict``). Steps:

1. Coarse scan: every combination of the parameters' scan values (``FitParameter.scan``; E over
   0.8-3 GPa), all in one simulate batch; the best MULTISTART points that are not neighbours start
   local fits (thrust is not monotone in E, so a fit from the default alone may end in the wrong basin).
2. ``scipy.optimize.least_squares`` (trust-region reflective, within the bounds), its Jacobian by
   forward differences with every perturbation in one batch (``predict``).
3. Covariance, identifiability, ``std_scaled`` and the misfit warning as every calibration fit
   has them (``calibrate.least_squares``: the covariance's Jacobian by a local regression, robust
   to the prediction's small jumps where the step count changes with a parameter).

Evaluated points can be kept in a cache file (JSON lines keyed by the data, the options and the
point), so an interrupted fit resumes without re-simulating them.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import math
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from featherstar.calibrate.least_squares import (COV_HALF_WIDTH, COV_NOISE_WARN, FD_STEP, MAX_EVALUATIONS,
                                                 LeastSquaresResult, checked_start, identifiability, multistart,
                                                 pick_starts, stencil_jacobian)
from featherstar.calibrate.observations import DEFAULT_USE, UNITS, Item, item_key, layout
from featherstar.calibrate.parameters import FIT_PARAMETERS
from featherstar.calibrate.predict import Settle, predict
from featherstar.feather import MODEL_VERSION, SimulationOptions
from featherstar.feather.params import DEFAULT_ELEMENTS

log = logging.getLogger(__name__)

@dataclasses.dataclass
class FitResult(LeastSquaresResult):
    """What a feather fit found and what it could not tell: ``LeastSquaresResult``'s fields (names:
    model-file keys; simulations: designs simulated) and

    Attributes:
        predicted, measured: (R,) the observation vector (``observations.layout``: units per
            block) -- its first entries are the thrust block, one per thrust measurement [N], when
            that block is used.
        blocks: (R,) the block name of each entry ("thrust", "profile", "shape", "tip_angle").
        use: the blocks the fit used (a sampler of the same fit passes it to Objective and Evaluator).
        elements: the chain's N in every simulation of the fit.
    """

    predicted: np.ndarray
    measured: np.ndarray
    blocks: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0, dtype=object))
    use: tuple[str, ...] = DEFAULT_USE
    elements: int = DEFAULT_ELEMENTS

    def block_summary(self) -> dict[str, dict[str, float | int | str]]:
        """Per block: entries ``n``, its share of the ``cost`` (1/2 sum r^2), ``rms`` of its weighted
        residuals, ``rms_error`` of predicted - measured in the block's ``unit``."""
        return block_summary(self.blocks, self.residuals, self.predicted, self.measured)


def block_summary(blocks: np.ndarray, residuals: np.ndarray, predicted: np.ndarray,
                  measured: np.ndarray) -> dict[str, dict[str, float | int | str]]:
    out: dict[str, dict[str, float | int | str]] = {}
    for b in dict.fromkeys(blocks):
        sel = blocks == b
        r = residuals[sel]
        e = predicted[sel] - measured[sel]
        if b == "tip_angle":
            e = np.angle(np.exp(1j * e))
        out[str(b)] = {"n": int(sel.sum()), "cost": 0.5 * float(np.sum(r ** 2)),
                       "rms": float(np.sqrt(np.mean(r ** 2))), "rms_error": float(np.sqrt(np.nanmean(e ** 2))),
                       "unit": UNITS[str(b)]}
    return out


class Evaluator:
    """Predictions (T, P) thetas -> (T, R) observation vectors (``observations.layout(measurements,
    use)``) with a memo (and an optional JSON-lines cache file for resuming)."""

    def __init__(self, measurements: Sequence[Item], names: Sequence[str], model, options: SimulationOptions,
                 cache: Path | None = None, use: Sequence[str] | None = None, elements: int = DEFAULT_ELEMENTS,
                 settle: Settle | None = None):
        self.measurements, self.names, self.model, self.options = list(measurements), tuple(names), model, options
        self.elements = int(elements)
        self.settle = settle if settle is not None and settle.active else None
        self.use = layout(self.measurements, use).use
        self.memo: dict[tuple, np.ndarray] = {}
        self.simulations = 0
        self.cache = cache
        key: list = [MODEL_VERSION, repr(options), repr(model.to_dict() if model else None), self.names,
                     [item_key(m) for m in self.measurements], list(self.use)]
        if self.elements != DEFAULT_ELEMENTS:  # the default keeps the key it had, so old caches still resume
            key.append(self.elements)
        if self.settle is not None:  # settled cycles predict within their tolerance, not exactly: their own points
            key.append(self.settle.key())
        self.ident = hashlib.sha256(json.dumps(key).encode()).hexdigest()
        if cache is not None and cache.is_file():
            for line in cache.read_text(encoding="utf-8").splitlines():
                try:
                    rec = json.loads(line)
                except json.JSONDecodeError:
                    continue  # a line cut by an interruption
                if rec.get("id") == self.ident:
                    self.memo[tuple(rec["theta"])] = np.array(rec["pred"], float)
            log.info("calibrate: %d evaluated points from %s", len(self.memo), cache)

    def __call__(self, thetas: np.ndarray) -> np.ndarray:
        thetas = np.atleast_2d(thetas)
        keys = [tuple(float(v) for v in t) for t in thetas]
        todo = [i for i, k in enumerate(keys) if k not in self.memo]
        if todo:
            extra = {} if self.settle is None else {"settle": self.settle}  # the fit's calls as they were
            pred = predict(self.measurements, self.names, thetas[todo], self.model, self.options, self.use,
                           self.elements, **extra)
            self.simulations += len(todo) * len(self.measurements)
            lines = []
            for i, p in zip(todo, pred):
                self.memo[keys[i]] = p
                lines.append(json.dumps({"id": self.ident, "theta": list(keys[i]),
                                         "pred": [None if not math.isfinite(v) else v for v in p]}))
            if self.cache is not None:
                self.cache.parent.mkdir(parents=True, exist_ok=True)
                with open(self.cache, "a", encoding="utf-8") as f:
                    f.write("\n".join(lines) + "\n")
        return np.array([np.asarray(self.memo[k], float) for k in keys])


class Objective:
    """The weighted residuals every fit and sampler minimises: r = (predicted - measured) / sigma.

    Attributes:
        measured, sigma: (R,) the observations and their standard errors (per block: [N], [m],
            [rad]); ``Evaluator``'s predictions (same ``use``) have the same length R.
        blocks: (R,) the block of each entry; use: the blocks used; nuisance: fitted stroke starts.
    """

    def __init__(self, measurements: Sequence[Item], use: Sequence[str] | None = None):
        lay = layout(measurements, use)
        self.measured, self.sigma, self.blocks, self.use, self.nuisance = \
            lay.measured, lay.sigma, lay.block, lay.use, lay.nuisance

    def residuals(self, pred: np.ndarray) -> np.ndarray:
        """(R,) weighted residuals of predictions ``pred`` (R,); a diverged (NaN) point is far from the data.
        (A tip angle's prediction is already within pi of its measurement: ``predict``.)"""
        r = (np.asarray(pred, float) - self.measured) / self.sigma
        return np.where(np.isfinite(r), r, 1e6)

    def block_summary(self, pred: np.ndarray) -> dict[str, dict[str, float | int | str]]:
        """Per block cost, RMS of the weighted residuals and of the errors (``FitResult.block_summary``)."""
        return block_summary(self.blocks, self.residuals(pred), np.asarray(pred, float), self.measured)

    def cost(self, pred: np.ndarray) -> float:
        """1/2 sum r^2."""
        return 0.5 * float(np.sum(self.residuals(pred) ** 2))


def _scan_points(names: Sequence[str]) -> np.ndarray:
    grids = np.meshgrid(*[np.array(FIT_PARAMETERS[n].scan) for n in names], indexing="ij")
    return np.column_stack([g.ravel() for g in grids])


def fit(measurements: Sequence[Item], names: Sequence[str], *, model=None,
        options: SimulationOptions | None = None, start: Sequence[float] | None = None, scan: bool = True,
        cache: Path | None = None, max_nfev: int = MAX_EVALUATIONS,
        progress: Callable[[str], None] | None = None, use: Sequence[str] | None = None,
        elements: int = DEFAULT_ELEMENTS) -> FitResult:
    """Fit ``names`` to ``measurements`` (see the module docstring).

    Args:
        model: a featherstar.model.Model the fit starts from (its other values held), or None.
        options: simulation options (cycles etc.); the fit and the data's model must agree on them.
        start: a start point instead of the scan's (edge units).
        cache: JSON-lines file of evaluated points (resume).
        use: the observation blocks (``observations.parse_use``; None: DEFAULT_USE).
        elements: the chain's N in every simulation (``check_discretisation`` refits at 2N).
        max_nfev: residual evaluations each local fit may spend; a best fit stopped on it has
            ``converged`` False and ``stopped_at_limit`` True (its points stay in ``cache``).
    """

    names = tuple(names)
    opts = options or SimulationOptions()
    params = [FIT_PARAMETERS[n] for n in names]
    low = np.array([p.low for p in params])
    high = np.array([p.high for p in params])
    scale = np.array([p.scale for p in params])
    objective = Objective(measurements, use)
    if objective.measured.size == 0:
        raise ValueError(f"calibrate: the blocks {', '.join(objective.use)} hold no observation of the data")
    measured = objective.measured
    residuals = objective.residuals
    ev = Evaluator(measurements, names, model, opts, cache, use, elements)

    if start is not None:
        starts = [checked_start(start, names, low, high)]
        scan_table = np.zeros((0, len(names) + 1))
    elif scan:
        pts = _scan_points(names)
        costs = np.array([objective.cost(p) for p in ev(pts)])
        scan_table = np.column_stack([pts, costs])
        # a competing basin: a non-neighbour (over 0.35 of a typical size away in some parameter)
        starts = pick_starts(pts, costs, lambda a, b: bool(np.max(np.abs(a - b) / scale) > 0.35))
        if progress:
            progress(f"scan: {len(pts)} points, best cost {float(np.min(costs)):.3g} at "
                     + ", ".join(f"{n}={v:g}" for n, v in zip(names, starts[0])))
    else:
        starts = [np.array([p.default for p in params])]
        scan_table = np.zeros((0, len(names) + 1))

    def fun(x):
        return residuals(ev(x[None])[0])

    def jac(x):
        steps = FD_STEP * scale
        # step inward at an upper bound so every perturbed point is feasible
        steps = np.where(x + steps > high, -steps, steps)
        pts = np.vstack([x[None], x[None] + np.diag(steps)])
        r = np.array([residuals(p) for p in ev(pts)])
        return ((r[1:] - r[0]) / steps[:, None]).T

    best = multistart(fun, jac, [np.clip(x0, low + 1e-12 * scale, high - 1e-12 * scale) for x0 in starts],
                      low, high, scale, max_nfev, progress)
    r = fun(best.x)
    J, spread = stencil_jacobian(lambda pts: np.array([residuals(p) for p in ev(pts)]), best.x, scale, low, high)
    if np.any(spread > COV_NOISE_WARN):
        log.warning("calibrate: the prediction is not smooth over +-%g of the scale of %s (non-smoothness %s of "
                    "the std): the std is uncertain by that much", COV_HALF_WIDTH,
                    ", ".join(n for n, v in zip(names, spread) if v > COV_NOISE_WARN),
                    ", ".join(f"{v:.2g}" for v in spread))
    ident = identifiability(J, scale, names)
    std, corr, identifiable, reason, sv = (ident.std, ident.correlation, ident.identifiable, ident.reason,
                                           ident.singular_values)
    pred = ev(best.x[None])[0]
    dof = max(1, len(measured) - len(names) - objective.nuisance)
    result = FitResult(names=names, best=best.x, std=std, correlation=corr, identifiable=identifiable,
                       unidentifiable_reason=reason, residuals=r, cost=float(best.cost), converged=bool(best.success),
                       message=str(best.message), simulations=ev.simulations, scan=scan_table, singular_values=sv,
                       reduced_chi_square=float(np.sum(r**2)) / dof, dof=dof, predicted=pred, measured=measured,
                       blocks=objective.blocks, use=objective.use, elements=ev.elements, status=int(best.status),
                       max_evaluations=int(max_nfev), evaluations=int(best.nfev))
    for w in result.warnings:
        log.warning("calibrate: %s", w)
    return result
