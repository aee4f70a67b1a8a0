"""The least-squares skeleton every calibration fit shares (``calibrate.fit`` for the feather,
``calibrate.swim.fit`` for the body): start points from a coarse scan, bounded multistart
least squares, a Jacobian robust to the simulation's small jumps, the covariance and what it
says about identifiability, and the result fields and uncertainty checks of both fits.

- ``pick_starts``: the best scan point, and a second start from a competing basin (the next best
  point that is not a neighbour, within SECOND_START_COST of the best cost), up to MULTISTART.
- ``multistart``: ``scipy.optimize.least_squares`` (trust-region reflective within the bounds) from
  each start, each with at most ``max_nfev`` residual evaluations (``--max-evaluations``); the best
  wins. A best local fit that stopped on that limit has not converged: ``LeastSquaresResult``
  keeps its status, and ``not_converged`` says so, naming the limit and the last cost.
- ``stencil_jacobian``: the covariance's Jacobian by a local regression over +-COV_HALF_WIDTH of
  each parameter's scale (a forward difference of 1e-4 that straddled one of the prediction's
  ~0.2 % jumps once made a derivative 16x too large and a std 60x too small).
- ``identifiability``: covariance (J^T J)^-1 with the data's standard errors taken as absolute
  (curve_fit's ``absolute_sigma=True``), correlations, and which parameters the data cannot fix
  (rank below the parameter count, or |correlation| above CORRELATION_LIMIT).
- ``LeastSquaresResult``: the fields both fits report, with ``std_scaled`` (std x sqrt(reduced
  chi-square) where that is above 1: lmfit's default, curve_fit's ``absolute_sigma=False``; never
  scaled down, since with few designs a small chi-square is luck) and ``warnings`` (a chi-square
  whose p-value under the data's own standard errors is below MISFIT_P_VALUE: the model does not fit).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Callable, Sequence

import numpy as np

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
#: Residual evaluations each local fit may spend (least_squares' ``max_nfev``; ``--max-evaluations``'
#: default): a one-parameter swim fit converges in 5-15, two parameters in 15-30 (docs/calibrate.md).
MAX_EVALUATIONS = 40
#: least_squares' status when it stopped on ``max_nfev`` (its only unsuccessful status for "trf").
STATUS_EVALUATION_LIMIT = 0


def checked_start(start: Sequence[float], names: Sequence[str], low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """``start`` (P,) as an array, or ValueError naming the first parameter outside [low, high]
    (P,): a start outside the bounds would be clamped onto one without a word."""
    x = np.asarray(start, float)
    if x.shape != (len(names),):
        raise ValueError(f"a start needs {len(names)} values ({', '.join(names)}), got {list(start)!r}")
    for name, v, lo, hi in zip(names, x, low, high):
        if not lo <= v <= hi:
            raise ValueError(f"start {name} {v:g} is outside the fit's bounds [{lo:g}, {hi:g}]")
    return x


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
    ``x_scale`` the parameters' typical sizes, at most ``max_nfev`` residual evaluations) from each
    start point (its OptimizeResult: ``status`` STATUS_EVALUATION_LIMIT where it stopped on the
    limit, ``success`` False then); ValueError without one."""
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


@dataclasses.dataclass
class LeastSquaresResult:
    """What a calibration fit found and what it could not tell (the fields every fit shares).

    Attributes:
        names: the fitted physical parameters; best: (Q,) the least-squares point [edge units]
            (Q >= P: a fit may add nuisance parameters after the P physical ones).
        std: (Q,) one standard deviation (NaN where unidentifiable); correlation: (Q, Q).
        identifiable: (Q,) bool; unidentifiable_reason: text, or "".
        residuals: (R,) weighted residuals at ``best``; cost: 1/2 sum r^2.
        converged: least_squares reported success; message: its message.
        simulations: simulations run (a cache's not counted); scan: (S, P+1) points and costs.
        singular_values: of the Jacobian scaled by the parameters' typical sizes.
        reduced_chi_square: sum r^2 / dof, about 1 when the standard errors are right.
        dof: the chi-square's degrees of freedom (residuals less fitted and profiled parameters).
        status: least_squares' status of the best local fit (STATUS_EVALUATION_LIMIT: it stopped on
            its evaluation limit); max_evaluations: that limit (residual evaluations per local fit);
            evaluations: the residual evaluations the best local fit made.
    """

    names: tuple[str, ...]
    best: np.ndarray
    std: np.ndarray
    correlation: np.ndarray
    identifiable: np.ndarray
    unidentifiable_reason: str
    residuals: np.ndarray
    cost: float
    converged: bool
    message: str
    simulations: int
    scan: np.ndarray
    singular_values: np.ndarray
    reduced_chi_square: float
    dof: int
    status: int = dataclasses.field(default=1, kw_only=True)
    max_evaluations: int = dataclasses.field(default=MAX_EVALUATIONS, kw_only=True)
    evaluations: int = dataclasses.field(default=0, kw_only=True)

    @property
    def stopped_at_limit(self) -> bool:
        """The best local fit stopped on its evaluation limit (so ``best`` is no minimum)."""
        return self.status == STATUS_EVALUATION_LIMIT

    def not_converged(self, limit_name: str = "max_nfev") -> str:
        """Why ``best`` is not a converged minimum ("" when it is), naming the evaluation limit as
        ``limit_name`` (the command's flag) and the last cost and point."""
        if self.converged:
            return ""
        point = ", ".join(f"{n} {v:.6g}" for n, v in zip(self.names, self.best))
        if self.stopped_at_limit:
            why = (f"the fit stopped at its evaluation limit ({limit_name} {self.max_evaluations} residual "
                   f"evaluations per local fit) without converging")
        else:
            why = f"the fit did not converge ({self.message})"
        return f"{why}: last cost {self.cost:.6g} at {point}; its values and std are not a fit's answer"

    def fitted(self) -> dict[str, float | None]:
        """{name: value, or None where unidentifiable} of the physical parameters."""
        return {n: (float(v) if ok else None) for n, v, ok in zip(self.names, self.best, self.identifiable)}

    @property
    def std_scaled(self) -> np.ndarray:
        """(Q,) ``std`` x sqrt(reduced chi-square) where that is above 1, else ``std`` [edge units]."""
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


def pick_starts(points: np.ndarray, costs: np.ndarray, apart: Callable[[np.ndarray, np.ndarray], bool],
                max_starts: int = MULTISTART) -> list[np.ndarray]:
    """Start points from a scan's (S, P) ``points`` and their ``costs`` (S,): the best, then the next
    best that is ``apart(point, start)`` from every start so far and within SECOND_START_COST of the
    best cost (a competing basin), up to ``max_starts``."""
    order = np.argsort(costs)
    starts = [points[order[0]]]
    for i in order[1:]:
        if len(starts) >= max_starts or costs[i] > SECOND_START_COST * costs[order[0]]:
            break
        if all(apart(points[i], s) for s in starts):
            starts.append(points[i])
    return starts
