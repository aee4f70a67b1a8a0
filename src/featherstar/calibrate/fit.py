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
3. Covariance (J^T J)^-1 of the weighted residuals, J by a local linear regression over
   +-COV_HALF_WIDTH of each parameter's scale (``stencil_jacobian``: the simulation's prediction
   jumps by ~0.2 % where its step count changes with a parameter, so a 1e-4 forward difference
   straddling a jump inflated that derivative 16x and the std 60x too small), with the data's standard errors taken as
   absolute (scipy's curve_fit ``absolute_sigma=True``): ``std``. When the reduced chi-square is
   above 1 the residuals are larger than the standard errors explain (a model that cannot fit the
   data, or standard errors that are too small), and ``std_scaled`` = std x sqrt(reduced
   chi-square) (lmfit's default, curve_fit's ``absolute_sigma=False``) is given beside it; it is
   never scaled down (with few designs a small chi-square is luck, and scaling by it would narrow
   intervals at random). A chi-square whose p-value under the data's own standard errors is below
   MISFIT_P_VALUE adds a warning (``FitResult.warnings``) saying the model does not fit.
   Correlations from the covariance. Unidentifiable: the Jacobian's rank (singular
   values above RANK_TOLERANCE of the largest, on parameters scaled to their typical size) is below
   the parameter count, or a correlation exceeds CORRELATION_LIMIT in magnitude; those parameters are
   reported without values.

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

from featherstar.calibrate.observations import DEFAULT_USE, UNITS, Item, item_key, layout
from featherstar.calibrate.parameters import FIT_PARAMETERS
from featherstar.calibrate.predict import predict
from featherstar.feather import MODEL_VERSION, SimulationOptions
from featherstar.feather.params import DEFAULT_ELEMENTS

log = logging.getLogger(__name__)

#: Singular values of the scaled Jacobian below this fraction of the largest count as zero: finite
#: differences of a fixed-step simulation carry relative noise ~1e-6 (step counts change with E).
RANK_TOLERANCE = 1e-6
#: |correlation| above which two parameters cannot be told apart by the data.
CORRELATION_LIMIT = 0.99
#: Null-vector components above this magnitude name a parameter as part of a rank deficiency: any
#: component leaves the parameter free along the null direction (only rounding makes it non-zero).
NULL_COMPONENT = 1e-3
#: Relative forward-difference step (of the parameter's typical size ``scale``) of the least-squares
#: Jacobian: it only steers the minimiser, which may then stop on a jump of the prediction (the cost
#: has a kink there), within ~jump / slope (~0.002 GPa of E for a rig design) of the smooth optimum,
#: well inside the std; the covariance uses ``stencil_jacobian``.
FD_STEP = 1e-4
#: Half-width of the covariance Jacobian's stencil, relative to each parameter's ``scale``. Large
#: against the prediction's jumps where the simulation's step count changes with the parameter, small
#: against the curvature (the symmetric stencil cancels the second derivative). Measured on the rig
#: design the jump was found on (benchmarks/bench_calibrate_jacobian.py: 40 x 140 mm, controller 1,
#: dT/dE 12.8 mN/GPa; jumps median 28 uN, max 82 uN, every ~0.016 GPa), the derivative's worst error
#: over E 1.88-1.92 GPa: forward 1e-4 17.5x (median 1 %); +-0.005 50 %; +-0.01 22 %; +-0.02 7.9 %
#: (median 2.9 %), of which 0.3 % truncation; +-0.04 6.8 %, of which 1.2 %; +-0.05 12 %, of which 1.8 %.
COV_HALF_WIDTH = 2e-2
#: Stencil offsets in units of the half-width (with the point itself): five points, so one jump
#: moves the slope by at most 0.6 J / h and the quadratic fit's residuals measure the non-smoothness.
COV_STENCIL = (-1.0, -0.5, 0.5, 1.0)
#: Warn when the prediction's non-smoothness over the stencil leaves a parameter's std uncertain by
#: more than this fraction (the Jacobian is then unreliable: widen COV_HALF_WIDTH). Rig fits of 4-15
#: designs show ~0.1 (their std then varies ~10 % with the point the fit stops at), below the std's
#: own uncertainty from the data's estimated standard errors, so that is not warned about.
COV_NOISE_WARN = 0.25
#: Warn that the model does not fit when the chi-square's upper-tail probability (its degrees of
#: freedom, the data's standard errors taken as right) is below this: noise alone would give so large
#: a chi-square once in 100 fits.
MISFIT_P_VALUE = 0.01
#: least_squares' stopping tolerances: a step below LSQ_XTOL of the parameters (relative; about 1e-6
#: of a rig fit's std) or a cost change below LSQ_FTOL (relative). At 1e-12 each local fit spent
#: half its simulations moving E by less than 1e-9 GPa.
LSQ_XTOL = 1e-8
LSQ_FTOL = 1e-10
#: Local fits started from the best scan points.
MULTISTART = 2
#: A second local fit starts only from a scan point whose cost is within this factor of the best's.
SECOND_START_COST = 3.0


@dataclasses.dataclass
class FitResult:
    """What a fit found and what it could not tell.

    Attributes:
        names: fitted parameters (model-file keys).
        best: (P,) the least-squares point [edge units].
        std: (P,) one standard deviation [edge units] (NaN where unidentifiable).
        correlation: (P, P).
        identifiable: (P,) bool.
        unidentifiable_reason: text, or "".
        residuals: (R,) weighted residuals at ``best``; predicted, measured: (R,) the observation
            vector (``observations.layout``: units per block) -- its first entries are the thrust
            block, one per thrust measurement [N], when that block is used.
        cost: 1/2 sum r^2; converged: least_squares reported success; message: its message.
        simulations: designs simulated (the cache's not counted); scan: (S, P+1) points and costs.
        singular_values: of the scaled Jacobian.
        reduced_chi_square: sum r^2 / (observations - parameters - nuisance offsets); about 1 when
            the standard errors are right.
        blocks: (R,) the block name of each entry ("thrust", "profile", "shape", "tip_angle").
        use: the blocks the fit used (a sampler of the same fit passes it to Objective and Evaluator).
        dof: degrees of freedom of the chi-square (observations - parameters - nuisance offsets).
        elements: the chain's N in every simulation of the fit.
    """

    names: tuple[str, ...]
    best: np.ndarray
    std: np.ndarray
    correlation: np.ndarray
    identifiable: np.ndarray
    unidentifiable_reason: str
    residuals: np.ndarray
    predicted: np.ndarray
    measured: np.ndarray
    cost: float
    converged: bool
    message: str
    simulations: int
    scan: np.ndarray
    singular_values: np.ndarray
    reduced_chi_square: float
    blocks: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0, dtype=object))
    use: tuple[str, ...] = DEFAULT_USE
    dof: int = 1
    elements: int = DEFAULT_ELEMENTS

    @property
    def std_scaled(self) -> np.ndarray:
        """(P,) ``std`` x sqrt(reduced chi-square) where that is above 1, else ``std`` [edge units]."""
        return self.std * math.sqrt(max(1.0, self.reduced_chi_square))

    @property
    def chi_square_p(self) -> float:
        """Probability that noise of the data's standard errors gives a chi-square at least this large."""
        from scipy.stats import chi2

        return float(chi2.sf(self.reduced_chi_square * self.dof, self.dof))

    @property
    def warnings(self) -> list[str]:
        """What the user must know before trusting ``std`` (empty when nothing)."""
        if self.reduced_chi_square <= 1.0 or self.chi_square_p >= MISFIT_P_VALUE:
            return []
        return [f"the model does not fit the data: reduced chi-square {self.reduced_chi_square:.3g} over {self.dof} "
                f"degrees of freedom (p = {self.chi_square_p:.2g}); the residuals are "
                f"{math.sqrt(self.reduced_chi_square):.2g}x the standard errors, so std understates the "
                "uncertainty: use std_scaled (std x sqrt(reduced chi-square)), or find what the model misses"]

    def fitted(self) -> dict[str, float | None]:
        return {n: (float(v) if ok else None) for n, v, ok in zip(self.names, self.best, self.identifiable)}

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
                 cache: Path | None = None, use: Sequence[str] | None = None, elements: int = DEFAULT_ELEMENTS):
        self.measurements, self.names, self.model, self.options = list(measurements), tuple(names), model, options
        self.elements = int(elements)
        self.use = layout(self.measurements, use).use
        self.memo: dict[tuple, np.ndarray] = {}
        self.simulations = 0
        self.cache = cache
        key: list = [MODEL_VERSION, repr(options), repr(model.to_dict() if model else None), self.names,
                     [item_key(m) for m in self.measurements], list(self.use)]
        if self.elements != DEFAULT_ELEMENTS:  # the default keeps the key it had, so old caches still resume
            key.append(self.elements)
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
            pred = predict(self.measurements, self.names, thetas[todo], self.model, self.options, self.use,
                           self.elements)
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


def stencil_jacobian(residuals: Callable[[np.ndarray], np.ndarray], x: np.ndarray, scale: np.ndarray,
                     low: np.ndarray, high: np.ndarray, half_width: float = COV_HALF_WIDTH,
                     stencil: Sequence[float] = COV_STENCIL) -> tuple[np.ndarray, np.ndarray]:
    """Jacobian (R, P) of ``residuals`` ((T, P) points -> (T, R), one batch for all) at ``x`` (P,)
    by a local regression per parameter, robust to small jumps of the prediction.

    Parameter p is moved to x_p + o h_p for o in (0,) + ``stencil``, h_p = ``half_width`` x
    ``scale``_p (the stencil is shifted, not shrunk, to stay within [low, high]; shrunk only where the
    bounds are narrower than 2 h_p); the slope of a quadratic least-squares fit in o (on a symmetric
    stencil the straight line's slope: the curvature cancels) is the derivative, so a jump of the
    prediction between two points moves it by at most ~0.6 jump / h rather than jump / step.

    Returns J (R, P) [residual units per edge unit] and spread (P,): the residuals of the quadratic
    fits (what no smooth function explains: jumps, noise; 2 degrees of freedom per entry, so a rough
    figure) propagated to each entry's slope and from there to the column's norm, as a fraction of it:
    about the relative uncertainty of the parameter's std that the non-smoothness leaves.
    """
    x = np.asarray(x, float)
    offsets = np.array([0.0, *stencil])
    h = np.minimum(half_width * np.asarray(scale, float), 0.5 * (high - low) / max(1.0, float(np.max(np.abs(offsets)))))
    # centre of the stencil: x, moved inward where a point would leave the bounds
    lo_room, hi_room = -float(offsets.min()), float(offsets.max())
    centre = np.clip(x, low + lo_room * h, high - hi_room * h)
    p_count = x.size
    pts = []
    for p in range(p_count):
        for o in offsets:
            q = x.copy()
            q[p] = centre[p] + o * h[p]
            pts.append(q)
    r = residuals(np.array(pts))
    k = offsets.size
    u = offsets  # positions in units of h (relative to the centre)
    design = np.column_stack([np.ones(k), u, u ** 2])
    pinv = np.linalg.pinv(design)  # (3, k): rows give intercept, slope, curvature
    J = np.empty((r.shape[1], p_count))
    spread = np.zeros(p_count)
    for p in range(p_count):
        rp = r[p * k:(p + 1) * k]  # (k, R)
        coef = pinv @ rp
        # slope at x (the centre's slope plus the curvature's shift where the stencil was moved)
        J[:, p] = (coef[1] + 2 * coef[2] * (x[p] - centre[p]) / h[p]) / h[p]
        dof = k - 3
        if dof > 0:
            res = rp - design @ coef
            noise = np.sqrt(np.sum(res ** 2, axis=0) / dof)  # (R,) per-observation scatter about the quadratic
            slope_noise = noise * np.linalg.norm(pinv[1]) / h[p]  # (R,) sd of each entry's slope
            # the std goes as 1 / |column|: its relative change from independent entry errors
            norm2 = float(J[:, p] @ J[:, p])
            spread[p] = float(np.linalg.norm(J[:, p] * slope_noise)) / norm2 if norm2 > 0 else math.inf
    return J, spread


@dataclasses.dataclass(frozen=True)
class Identifiability:
    """What a Jacobian of weighted residuals tells of the parameters (absolute sigma).

    Attributes:
        std: (Q,) one standard deviation (NaN where unidentifiable); correlation: (Q, Q).
        identifiable: (Q,) bool; reason: why some are not, or "".
        singular_values: of the Jacobian scaled by the parameters' typical sizes.
    """

    std: np.ndarray
    correlation: np.ndarray
    identifiable: np.ndarray
    reason: str
    singular_values: np.ndarray


def identifiability(J: np.ndarray, scale: np.ndarray, names: Sequence[str]) -> Identifiability:
    """Covariance (J^T J)^-1 of a (R, Q) Jacobian of weighted residuals, and which parameters it
    determines: a rank below Q (singular values of J scaled by ``scale`` under RANK_TOLERANCE of
    the largest) names the parameters in the null vectors (components above NULL_COMPONENT); a
    |correlation| above CORRELATION_LIMIT names the pair. Neither gets a std."""
    names = list(names)
    Q = len(names)
    js = J * np.asarray(scale)[None, :]
    if js.size:
        _, sv, vt = np.linalg.svd(js, full_matrices=True)  # vt (Q, Q): its rows past the rank span the null space
    else:
        sv, vt = np.zeros(0), np.zeros((0, Q))
    rank = int(np.sum(sv > RANK_TOLERANCE * (sv[0] if sv.size else 1.0)))
    identifiable = np.ones(Q, bool)
    reasons = []
    with np.errstate(invalid="ignore", divide="ignore"):
        cov = np.linalg.pinv(J.T @ J, rcond=RANK_TOLERANCE**2)
        d = np.sqrt(np.clip(np.diag(cov), 0, None))
        corr = cov / np.outer(d, d)
    if rank < Q:
        null = vt[rank:]
        involved = [i for i in range(Q) if np.max(np.abs(null[:, i])) > NULL_COMPONENT]
        identifiable[involved] = False
        reasons.append(f"rank-deficient Jacobian: rank {rank} < {Q} parameters (singular values "
                       f"{', '.join(f'{s:.3g}' for s in sv)}); the data cannot determine "
                       + ", ".join(names[i] for i in involved))
        if J.shape[0] < Q:  # fewer observations than parameters: no correlation means anything
            corr = np.full_like(corr, np.nan)
    pairs = [(i, j, corr[i, j]) for i in range(Q) for j in range(i + 1, Q)
             if identifiable[i] and identifiable[j] and abs(corr[i, j]) > CORRELATION_LIMIT]
    for i, j, _ in pairs:
        identifiable[i] = identifiable[j] = False
    if pairs:
        reasons.append("; ".join(f"{names[i]} and {names[j]} correlated {c:+.4f}" for i, j, c in pairs)
                       + f" (|correlation| > {CORRELATION_LIMIT}): the data fix only a combination of them")
    return Identifiability(np.where(identifiable, d, np.nan), corr, identifiable, "; ".join(reasons), sv)


def multistart(fun: Callable[[np.ndarray], np.ndarray], jac: Callable[[np.ndarray], np.ndarray],
               starts: Sequence[np.ndarray], low: np.ndarray, high: np.ndarray, scale: np.ndarray,
               max_nfev: int, progress: Callable[[str], None] | None = None):
    """The best of ``scipy.optimize.least_squares`` (trust-region reflective within the bounds,
    ``x_scale`` the parameters' typical sizes) from each start point; ValueError without one."""
    from scipy.optimize import least_squares

    best = None
    for x0 in starts:
        res = least_squares(fun, x0, jac=jac, bounds=(low, high), x_scale=scale, method="trf",
                            xtol=LSQ_XTOL, ftol=LSQ_FTOL, gtol=1e-12, max_nfev=max_nfev)
        if progress:
            progress(f"local fit from {np.array2string(np.asarray(x0), precision=4)}: cost {res.cost:.6g}, "
                     f"{res.message}")
        if best is None or res.cost < best.cost:
            best = res
    if best is None:
        raise ValueError("calibrate: no start point for the fit")
    return best


def _scan_points(names: Sequence[str]) -> np.ndarray:
    grids = np.meshgrid(*[np.array(FIT_PARAMETERS[n].scan) for n in names], indexing="ij")
    return np.column_stack([g.ravel() for g in grids])


def fit(measurements: Sequence[Item], names: Sequence[str], *, model=None,
        options: SimulationOptions | None = None, start: Sequence[float] | None = None, scan: bool = True,
        cache: Path | None = None, max_nfev: int = 40,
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
        starts = [np.clip(np.asarray(start, float), low, high)]
        scan_table = np.zeros((0, len(names) + 1))
    elif scan:
        pts = _scan_points(names)
        costs = np.array([objective.cost(p) for p in ev(pts)])
        scan_table = np.column_stack([pts, costs])
        order = np.argsort(costs)
        starts = [pts[order[0]]]
        for i in order[1:]:  # a competing basin: the next best non-neighbour within SECOND_START_COST
            if len(starts) >= MULTISTART or costs[i] > SECOND_START_COST * costs[order[0]]:
                break
            if all(np.max(np.abs(pts[i] - s) / scale) > 0.35 for s in starts):
                starts.append(pts[i])
        if progress:
            progress(f"scan: {len(pts)} points, best cost {costs[order[0]]:.3g} at "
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
    result = FitResult(names, best.x, std, corr, identifiable, reason, r, pred, measured, float(best.cost),
                       bool(best.success), str(best.message), ev.simulations, scan_table, sv,
                       float(np.sum(r**2)) / dof, objective.blocks, objective.use, dof, ev.elements)
    for w in result.warnings:
        log.warning("calibrate: %s", w)
    return result
