"""The posterior of fitted parameters: emcee's ensemble sampler over uniform (bounded) priors.

    p(theta | data) ~ L(theta) on [low, high] (``FIT_PARAMETERS``' bounds), 0 outside;
    log L = -1/2 sum r^2, r = ``Objective(measurements).residuals(Evaluator(...)(theta))``

so whatever the fit's objective weighs (thrust means, profiles, shapes) the posterior weighs the
same way. A point outside the bounds is refused before it is simulated.

Sampler: ``emcee.EnsembleSampler`` with ``vectorize=True``: every walker a move proposes for is
one ``Evaluator`` batch (one simulate call). Moves, mixed per step:

- where the fit's Jacobian covariance is usable (every parameter identifiable): an independence
  Metropolis-Hastings proposal, a multivariate t (``PROPOSAL_DOF`` degrees of freedom) around the
  least-squares point with ``PROPOSAL_INFLATION``^2 x the Jacobian covariance (weight
  ``PROPOSAL_WEIGHT``; all walkers in one batch), and emcee's differential-evolution move for the
  rest (half the walkers per batch), which adapts where the posterior is not the Jacobian's
  Gaussian. On a 2-D Gaussian with correlation 0.95 and a proposal off by half a standard
  deviation and 10 % in scale, this mix gave an autocorrelation time of ~4 steps against ~26 for
  emcee's default stretch move and ~11 for differential evolution alone (8 walkers, 3000 steps),
  i.e. 6x fewer simulations per independent sample;
- otherwise (a rank-deficient or degenerate fit): differential evolution (0.8) and its snooker
  variant (0.2), emcee's recommendation for such posteriors.

Delayed acceptance (Christen & Fox 2005, "Markov chain Monte Carlo using an approximation"):
after SCREEN_WARMUP_STEPS steps of the plain moves, a quadratic model in the parameters of each
weighted residual (``posterior``; of log L where the likelihood gives no residuals) -- least
squares on the points evaluated so far whose log L is within SCREEN_WINDOW of the best, weighted
by pi^SCREEN_WEIGHT, used only if full rank (and, of log L, concave) -- screens every proposal
before it is simulated: stage 1 accepts y from x with min(1, pi~(y) q(x | y) / (pi~(x) q(y | x)))
on the model alone, and only the survivors are simulated, stage 2 accepting with
min(1, pi(y) pi~(x) / (pi(x) pi~(y))). The chain's stationary
distribution is the exact posterior whatever the model (a poor model only wastes simulations, and
the second stage's acceptance, reported, says how good it is); the model is fitted once and kept,
a finite adaptation (Roberts & Rosenthal 2007). Every chain state still costs at most one
likelihood evaluation; a proposal the first stage refuses costs none, and with the independence
proposal's acceptance near one half that halves the evaluations per kept sample without changing tau.

Settled cycles (``settle``; ``predict.Settle``): a design whose cycle means have converged after
k < cycles periods at the least-squares point runs k periods, each run checked for the change
still to come (below 1e-4 of the item's sigma, else rerun with every period): log L moves by at
most 1e-4 x sum |r|, far below the Monte-Carlo error.

Start: the walkers in a small ball (``BALL`` x the Jacobian std, or x 0.1 of the parameter's scale
where that is missing) around the least-squares point, mirrored into the bounds (clipping would put
several walkers on the same bound value).

Burn-in and thinning (``plan``): the integrated autocorrelation time tau of each parameter
(``emcee.autocorr.integrated_time``) on the chain after its first quarter. When that part is at
least ``TAU_RELIABLE`` x tau long (emcee's own criterion) the estimate counts: burn-in
``BURN_TAUS`` x tau_max steps, thinning by max(1, floor(tau_max / 2)) (emcee's advice: discard a
few tau, thin by about half of it). Otherwise a fixed fraction ``FALLBACK_BURN`` of the steps is
discarded, and ``tau_reliable`` is false. With a target of N samples the chain is extended until
N thinned samples follow the burn-in (at most ``MAX_STEP_FACTOR`` x the first round), and the last
N are kept.

Interruption: the Evaluator's cache keeps every evaluated point, and the sampler's random state
is seeded, so a rerun with the same seed proposes the same points and replays them from the cache
without simulating (emcee's own backend is not needed).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from featherstar.calibrate.fit import Evaluator, FitResult, Objective
from featherstar.calibrate.predict import Settle, settle_plan
from featherstar.calibrate.observations import Item
from featherstar.calibrate.parameters import FIT_PARAMETERS
from featherstar.calibrate.posterior.settings import DEFAULT_SAMPLES, check_settings
from featherstar.feather import SimulationOptions

log = logging.getLogger(__name__)

#: The start ball's radius, as a fraction of the Jacobian std (or of the parameter's scale x 0.1).
BALL = 1e-2
#: Independence proposal: t with this many degrees of freedom (heavier tails than the Gaussian it
#: approximates), the Jacobian covariance widened by this factor in std, and its weight in the mix.
PROPOSAL_DOF = 4
PROPOSAL_INFLATION = 1.5
PROPOSAL_WEIGHT = 0.7
#: Burn-in in autocorrelation times, and the fraction of the chain discarded when tau cannot be trusted.
BURN_TAUS = 3
FALLBACK_BURN = 0.5
#: tau counts when the chain it is estimated on is at least this many tau long (emcee's ``tol``).
TAU_RELIABLE = 50
#: Steps of the first round beyond the samples' share: room for the burn-in.
FIRST_BURN_STEPS = 20
#: A run for N samples stops extending at this multiple of its first round (fewer samples then, with a warning).
MAX_STEP_FACTOR = 8
#: Steps between progress reports.
CHUNK = 25
#: Delayed acceptance (``_Screen``): steps run with the plain moves before the screen's quadratic
#: model of log L is fitted, at least this many evaluated points per coefficient of that model, and
#: the points that enter the fit: log L within SCREEN_WINDOW of the best one (7.7 sigma in one dimension).
SCREEN_WARMUP_STEPS = 5
SCREEN_POINTS_PER_COEF = 6
SCREEN_WINDOW = 30.0
#: Each point's row in that least-squares fit is weighted by pi^SCREEN_WEIGHT (its squared error by
#: pi^(2 x SCREEN_WEIGHT)): the model is most accurate where the chain spends its time. On the
#: issue's 15 designs (400 draws of the independence proposal, 48 of them fitted, the rest scored)
#: the second stage accepted 0.80 of the survivors with a quadratic log L, 0.97 with quadratic
#: residuals, 0.99 with quadratic residuals weighted so (0.997 cubic: not worth its points).
SCREEN_WEIGHT = 0.25


@dataclasses.dataclass
class PosteriorResult:
    """Posterior samples and how they were drawn.

    Attributes:
        names: parameters (model-file keys, edge units).
        samples: (S, P) kept samples [edge units]; log_prob: (S,) their log posterior (up to a constant).
        mean, std, q025, q975: (P,) posterior mean, standard deviation and 2.5 / 97.5 % quantiles.
        acceptance: mean acceptance fraction of the walkers over the whole run.
        tau: (P,) integrated autocorrelation time [steps] (NaN where it could not be estimated);
        tau_reliable: the chain was at least TAU_RELIABLE x tau long.
        walkers, steps: ensemble size and steps run; burn_in [steps] discarded; thin: every thin-th step kept.
        burn_rule: how burn-in and thinning were chosen (text).
        evaluations: log-likelihood evaluations (walker positions); simulations: designs simulated
            (the cache's not counted; set by ``posterior``).
        moves: the moves and their weights (text); seed: the sampler's seed; warnings: texts.
        screen_from: the step delayed acceptance began at (None: every proposal was simulated);
            screened: proposals its first stage refused unsimulated; screen_confirmed: the second
            stage's acceptance (NaN before any). settle: settled cycles (``posterior``: cycles per
            item, designs run short, reruns with every cycle), or None.
    """

    names: tuple[str, ...]
    samples: np.ndarray
    log_prob: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    q025: np.ndarray
    q975: np.ndarray
    acceptance: float
    tau: np.ndarray
    tau_reliable: bool
    walkers: int
    steps: int
    burn_in: int
    thin: int
    burn_rule: str
    evaluations: int
    moves: str
    seed: int
    simulations: int = 0
    warnings: list[str] = dataclasses.field(default_factory=list)
    screen_from: int | None = None
    screened: int = 0
    screen_confirmed: float = math.nan
    settle: dict[str, Any] | None = None

    @property
    def effective_samples(self) -> float:
        """Effective sample size of the kept samples, len(samples) x thin / max(tau) (NaN without tau)."""
        t = float(np.max(self.tau)) if self.tau.size and np.all(np.isfinite(self.tau)) else math.nan
        return len(self.samples) * self.thin / max(t, 1.0) if math.isfinite(t) else math.nan

    def summary(self) -> dict[str, Any]:
        """The ``posterior`` object of the ``--json`` summary (edge units; null for what is unknown)."""
        def per(a):
            return {n: (float(v) if math.isfinite(v) else None) for n, v in zip(self.names, a)}

        ess = self.effective_samples
        screen: dict[str, Any] | None = None
        if self.screen_from is not None:  # (no nulls inside: the model file's [fit] is TOML)
            screen = {"from_step": self.screen_from, "screened": self.screened}
            if math.isfinite(self.screen_confirmed):
                screen["second_stage_acceptance"] = self.screen_confirmed
        return {"samples": int(len(self.samples)), "walkers": self.walkers, "steps": self.steps,
                "burn_in": self.burn_in, "thin": self.thin, "burn_rule": self.burn_rule,
                "mean": per(self.mean), "std": per(self.std), "q2_5": per(self.q025), "q97_5": per(self.q975),
                "acceptance": self.acceptance, "tau": per(self.tau), "tau_reliable": self.tau_reliable,
                "effective_samples": ess if math.isfinite(ess) else None,
                "evaluations": self.evaluations, "simulations": self.simulations, "moves": self.moves,
                "delayed_acceptance": screen, "settled_cycles": self.settle,
                "seed": self.seed, "warnings": list(self.warnings)}


class _IndependenceProposal:
    """A multivariate t proposal around ``center`` (emcee MHMove's proposal function): returns the
    proposed points and log q(x0) - log q(x_new), which makes the independence sampler exact."""

    def __init__(self, center: np.ndarray, cov: np.ndarray, dof: float):
        self.center, self.cov, self.dof = np.asarray(center, float), np.asarray(cov, float), float(dof)
        self.chol = np.linalg.cholesky(self.cov)

    def log_q(self, x: np.ndarray) -> np.ndarray:
        from scipy.stats import multivariate_t

        return np.atleast_1d(multivariate_t.logpdf(x, self.center, self.cov, df=self.dof))

    def __call__(self, x0: np.ndarray, random) -> tuple[np.ndarray, np.ndarray]:
        n, d = x0.shape
        z = random.standard_normal((n, d)) @ self.chol.T
        g = random.chisquare(self.dof, n) / self.dof
        new = self.center + z / np.sqrt(g)[:, None]
        return new, self.log_q(x0) - self.log_q(new)


class _Screen:
    """Delayed acceptance's first stage (module docstring): a quadratic model in the parameters,
    least squares over evaluated points, of log L, or where the likelihood gives its weighted
    residuals r of each r (log L~ = -1/2 sum r~^2); -inf outside the box; ``coef`` None until fitted.
    Counts the proposals it refused (not simulated) and the second stage's verdicts."""

    def __init__(self, low: np.ndarray, high: np.ndarray, center: np.ndarray, width: np.ndarray):
        self.low, self.high, self.center, self.width = low, high, center, width
        self.coef: np.ndarray | None = None
        self.of_residuals = False
        self.points = 0
        self.from_step = 0
        self.screened = self.passed = self.confirmed = 0

    def _features(self, x: np.ndarray) -> np.ndarray:
        u = (np.atleast_2d(x) - self.center) / self.width
        i, j = np.triu_indices(u.shape[1])
        return np.column_stack([np.ones(len(u)), u, u[:, i] * u[:, j]])

    def fit(self, x: np.ndarray, ll: np.ndarray, step: int, r: np.ndarray | None = None) -> bool:
        """Fit the model to points ``x`` (K, P) with log likelihoods ``ll`` (K,) (and weighted
        residuals ``r`` (K, R), or None); False (and no model) with too few points, a
        rank-deficient fit, or a model of log L that is not concave (its Hessian not negative
        definite: a posterior's model must fall off in every direction; -1/2 sum r~^2 is bounded)."""
        p = x.shape[1]
        ncoef = 1 + p + p * (p + 1) // 2
        ok = np.isfinite(ll)
        if not ok.any():
            return False
        keep = ok & (ll >= ll[ok].max() - SCREEN_WINDOW)
        _, first = np.unique(x[keep], axis=0, return_index=True)
        idx = np.flatnonzero(keep)[np.sort(first)]
        if len(idx) < SCREEN_POINTS_PER_COEF * ncoef:
            return False
        # rows weighted by pi^SCREEN_WEIGHT (squared errors by its square): the model is best where the chain is
        wt = np.exp(SCREEN_WEIGHT * (ll[idx] - ll[idx].max()))
        a = self._features(x[idx]) * wt[:, None]
        coef, _, rank, _ = np.linalg.lstsq(a, ll[idx] * wt if r is None else r[idx] * wt[:, None], rcond=None)
        if rank < ncoef:
            return False
        if r is None:
            hess = np.zeros((p, p))
            i, j = np.triu_indices(p)
            hess[i, j] = coef[1 + p:]
            hess = hess + hess.T  # d2/du_i du_j of sum_{i<=j} c_ij u_i u_j
            if not np.all(np.linalg.eigvalsh(hess) < 0):
                return False
        self.coef, self.of_residuals, self.points, self.from_step = coef, r is not None, len(idx), step
        return True

    def modelled(self) -> str:
        return "the weighted residuals" if self.of_residuals else "log L"

    def __call__(self, x: np.ndarray) -> np.ndarray:
        assert self.coef is not None
        out = self._features(x) @ self.coef
        if self.of_residuals:
            out = -0.5 * np.sum(out ** 2, axis=1)
        inside = np.all((x >= self.low) & (x <= self.high), axis=1)
        return np.where(inside, out, -np.inf)

    def decide(self, model, x: np.ndarray, lp_x: np.ndarray, y: np.ndarray,
               factors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Delayed acceptance of proposals ``y`` from walkers at ``x`` (log posterior ``lp_x``;
        ``factors``: the proposal's log q(x | y) - log q(y | x)): (accepted, log posterior at y,
        -inf where not evaluated). Stage 1 with the model (no simulation), stage 2 with the
        likelihood on the survivors, ratio pi(y) pi~(x) / (pi(x) pi~(y)): exact for any model."""
        n = len(y)
        s_y, s_x = self(y), self(x)
        u1, u2 = np.log(model.random.rand(n)), np.log(model.random.rand(n))
        first = u1 < s_y - s_x + factors
        lp_y = np.full(n, -np.inf)
        if first.any():
            lp_y[first] = model.compute_log_prob_fn(y[first])[0]
        accepted = np.zeros(n, dtype=bool)
        accepted[first] = u2[first] < (lp_y[first] - lp_x[first]) - (s_y[first] - s_x[first])
        self.screened += int(n - first.sum())
        self.passed += int(first.sum())
        self.confirmed += int(accepted.sum())
        return accepted, lp_y


def _screened_moves(emcee):
    """emcee's MH and red-blue moves with a delayed-acceptance ``screen`` (plain while it has no model)."""
    from emcee.state import State

    class ScreenedMH(emcee.moves.MHMove):
        def __init__(self, proposal, screen: _Screen):
            super().__init__(proposal)
            self.screen = screen

        def propose(self, model, state):
            if self.screen.coef is None:
                return super().propose(model, state)
            q, factors = self.get_proposal(state.coords, model.random)
            accepted, lp = self.screen.decide(model, state.coords, state.log_prob, q, factors)
            return self.update(state, State(q, log_prob=lp), accepted), accepted

    def red_blue(move, model, state):
        # emcee's RedBlueMove.propose with the screen between proposal and likelihood
        nwalkers = len(state.coords)
        move.setup(state.coords)
        accepted = np.zeros(nwalkers, dtype=bool)
        inds = np.arange(nwalkers) % move.nsplits
        if move.randomize_split:
            model.random.shuffle(inds)
        for split in range(move.nsplits):
            s1 = inds == split
            sets = [state.coords[inds == j] for j in range(move.nsplits)]
            q, factors = move.get_proposal(sets[split], sets[:split] + sets[split + 1:], model.random)
            acc, lp = move.screen.decide(model, state.coords[s1], state.log_prob[s1], q, factors)
            accepted[s1] = acc
            state = move.update(state, State(q, log_prob=lp), accepted, s1)
        return state, accepted

    class ScreenedRedBlue:
        """Mixin for emcee's red-blue moves (DE, snooker): the screen between proposal and likelihood."""

        def __init__(self, screen: _Screen):
            super().__init__()
            self.screen = screen

        def propose(self, model, state):
            return super().propose(model, state) if self.screen.coef is None else red_blue(self, model, state)

    class ScreenedDE(ScreenedRedBlue, emcee.moves.DEMove):
        pass

    class ScreenedSnooker(ScreenedRedBlue, emcee.moves.DESnookerMove):
        pass

    return ScreenedMH, ScreenedDE, ScreenedSnooker


def _usable_cov(cov: np.ndarray | None, n: int) -> np.ndarray | None:
    if cov is None:
        return None
    cov = np.asarray(cov, float)
    if cov.shape != (n, n) or not np.all(np.isfinite(cov)):
        return None
    try:
        np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:
        return None
    return cov


def _moves(emcee, center: np.ndarray, cov: np.ndarray | None, screen: _Screen):
    mh, de, snooker = _screened_moves(emcee)
    if cov is not None:
        prop = _IndependenceProposal(center, PROPOSAL_INFLATION**2 * cov, PROPOSAL_DOF)
        return ([(mh(prop, screen), PROPOSAL_WEIGHT), (de(screen), 1 - PROPOSAL_WEIGHT)],
                f"independence t({PROPOSAL_DOF}) around the least-squares point with {PROPOSAL_INFLATION:g}^2 x "
                f"the Jacobian covariance ({PROPOSAL_WEIGHT:g}), differential evolution ({1 - PROPOSAL_WEIGHT:g})")
    return ([(de(screen), 0.8), (snooker(screen), 0.2)], "differential evolution (0.8), DE snooker (0.2)")


def _mirror(x: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """``x`` reflected into [low, high] (each coordinate; a ball wider than the box is clipped)."""
    x = np.where(x < low, 2 * low - x, x)
    x = np.where(x > high, 2 * high - x, x)
    return np.clip(x, low, high)


def plan(chain: np.ndarray, samples: int | None) -> tuple[np.ndarray, bool, int, int, str, int]:
    """Burn-in and thinning of ``chain`` (steps, walkers, P) and the steps a target needs.

    Returns (tau (P,), reliable, burn_in, thin, rule, steps_needed): steps_needed is the chain
    length that gives ``samples`` thinned samples after the burn-in (0 without a target)."""
    from emcee.autocorr import integrated_time

    n, walkers, _ = chain.shape
    start = n // 4
    with np.errstate(invalid="ignore", divide="ignore"):
        try:
            tau = np.asarray(integrated_time(chain[start:], c=5, tol=0, quiet=True), float)
        except Exception as exc:  # emcee raises on chains too short to estimate anything
            log.debug("posterior: no autocorrelation time (%s)", exc)
            tau = np.full(chain.shape[2], np.nan)
    tmax = float(np.max(tau)) if np.all(np.isfinite(tau)) and tau.size else math.nan
    reliable = math.isfinite(tmax) and (n - start) >= TAU_RELIABLE * tmax
    thin = max(1, int(math.floor(tmax / 2))) if math.isfinite(tmax) else 1
    per_walker = math.ceil(samples / walkers) if samples else 0
    if reliable:
        burn = int(math.ceil(BURN_TAUS * tmax))
        rule = (f"tau {tmax:.3g} steps estimated on {n - start} steps (>= {TAU_RELIABLE} tau): burn-in "
                f"{BURN_TAUS} tau = {burn} steps, thinned by floor(tau / 2) = {thin}")
        need = burn + thin * per_walker
    else:
        burn = int(math.ceil(FALLBACK_BURN * n))
        rule = (f"tau {'%.3g' % tmax if math.isfinite(tmax) else 'unknown'} not reliable on {n - start} steps "
                f"(< {TAU_RELIABLE} tau): burn-in the first {FALLBACK_BURN:g} of the chain = {burn} steps, "
                f"thinned by {thin}")
        need = int(math.ceil(thin * per_walker / (1 - FALLBACK_BURN))) + 1
    burn = min(burn, n - 1)
    return tau, reliable, burn, thin, rule, (need if samples else 0)


def sample(log_likelihood: Callable[[np.ndarray], np.ndarray], low: Sequence[float] | np.ndarray,
           high: Sequence[float] | np.ndarray, center: Sequence[float] | np.ndarray, *,
           names: Sequence[str] | None = None, width: Sequence[float] | np.ndarray | None = None,
           cov: np.ndarray | None = None, walkers: int | None = None, samples: int | None = DEFAULT_SAMPLES,
           steps: int | None = None, seed: int = 0, screen: bool = True,
           progress: Callable[[str], None] | None = None) -> PosteriorResult:
    """Sample the posterior ~ exp(log_likelihood) on the box [low, high] (uniform prior).

    Args:
        log_likelihood: (K, P) points inside the box -> (K,) log likelihoods, in one call (a batch),
            or (K, R) weighted residuals r (log L = -1/2 sum r^2; the screen then models each r).
        low, high: (P,) the prior's support; center: (P,) the least-squares point, where the walkers start.
        width: (P,) typical posterior widths for the start ball (the Jacobian std; default 0.1 x (high - low)).
        cov: (P, P) the Jacobian covariance for the independence proposal, or None (differential evolution only).
        walkers: ensemble size (default ``default_walkers``); samples: kept samples (extend until
            reached) or steps: exactly this many steps (one of the two).
        seed: the start ball's and the sampler's random state.
        screen: delayed acceptance (module docstring) once a quadratic model fits the evaluated
            points; False: every proposal is evaluated.
    """
    import emcee

    low_a, high_a = np.asarray(low, float), np.asarray(high, float)
    center_a = np.clip(np.asarray(center, float), low_a, high_a)
    p = len(center_a)
    names = tuple(names) if names is not None else tuple(f"p{i}" for i in range(p))
    walkers, samples, steps = check_settings(p, walkers, samples, steps)
    if np.any(high_a <= low_a):
        raise ValueError(f"posterior: bounds need low < high, got low {low_a} and high {high_a}")
    w = np.asarray(width, float) if width is not None else np.full(p, np.nan)
    w = np.where(np.isfinite(w) & (w > 0), w, 0.1 * (high_a - low_a))
    rng = np.random.default_rng(seed)
    start = _mirror(center_a + BALL * w * rng.standard_normal((walkers, p)), low_a, high_a)
    cov = _usable_cov(cov, p)
    scr = _Screen(low_a, high_a, center_a, w)
    moves, moves_text = _moves(emcee, center_a, cov, scr)
    evaluated: list[tuple[np.ndarray, np.ndarray, np.ndarray | None]] = []  # (points, log L, r) for the screen

    def log_prob(x: np.ndarray) -> np.ndarray:
        x = np.atleast_2d(x)
        out = np.full(len(x), -np.inf)
        inside = np.all((x >= low_a) & (x <= high_a), axis=1)
        if inside.any():
            val = np.asarray(log_likelihood(x[inside]), float)
            r = val if val.ndim == 2 else None
            out[inside] = -0.5 * np.sum(val ** 2, axis=1) if r is not None else val
            evaluated.append((x[inside].copy(), out[inside].copy(), r))
        return out

    def fit_screen(step: int) -> bool:
        r = None if any(e[2] is None for e in evaluated) else np.concatenate([e[2] for e in evaluated])
        return scr.fit(np.concatenate([e[0] for e in evaluated]), np.concatenate([e[1] for e in evaluated]), step, r)

    sampler = emcee.EnsembleSampler(walkers, p, log_prob, moves=moves, vectorize=True)
    sampler.random_state = np.random.RandomState(seed).get_state()
    first = steps if steps is not None else FIRST_BURN_STEPS + math.ceil((samples or 0) / walkers)
    target, done = first, 0
    state: np.ndarray | None = start
    warnings: list[str] = []
    while True:
        while done < target:
            n = min(CHUNK, target - done)
            if screen and scr.coef is None:
                n = min(n, max(1, SCREEN_WARMUP_STEPS - done))
            sampler.run_mcmc(state, n, progress=False, skip_initial_state_check=True)
            state, done = None, done + n
            if screen and scr.coef is None and done >= SCREEN_WARMUP_STEPS and done < target and fit_screen(done) \
                    and progress:
                progress(f"posterior: delayed acceptance from step {done}: a quadratic model of "
                         f"{scr.modelled()} on {scr.points} evaluated points screens the proposals")
            if progress:
                progress(f"posterior: {done} / {target} steps of {walkers} walkers, acceptance "
                         f"{float(np.mean(sampler.acceptance_fraction)):.2f}"
                         + (f", {scr.screened} proposals screened out unsimulated" if scr.coef is not None else ""))
        tau, reliable, burn, thin, rule, need = plan(sampler.get_chain(), samples)
        if steps is not None or need <= done:
            break
        if done >= MAX_STEP_FACTOR * first:
            warnings.append(f"stopped at {done} steps ({MAX_STEP_FACTOR} x the first {first}) before {samples} "
                            f"samples: {rule}")
            log.warning("posterior: %s", warnings[-1])
            break
        target = min(max(need, int(math.ceil(1.25 * done))), MAX_STEP_FACTOR * first)
        if progress:
            progress(f"posterior: {rule}; extending to {target} steps")
    chain = sampler.get_chain(discard=burn, thin=thin, flat=True)
    lp = sampler.get_log_prob(discard=burn, thin=thin, flat=True)
    if samples is not None:
        chain, lp = chain[-samples:], lp[-samples:]
    acceptance = float(np.mean(sampler.acceptance_fraction))
    if acceptance < 0.05:
        warnings.append(f"acceptance fraction {acceptance:.3f}: the walkers hardly moved; the samples are unreliable")
        log.warning("posterior: %s", warnings[-1])
    evaluations = int(sum(len(e[1]) for e in evaluated))
    if scr.coef is not None:
        moves_text += (f"; delayed acceptance from step {scr.from_step} (a quadratic model of {scr.modelled()} on "
                       f"{scr.points} evaluated points screens each proposal before it is simulated)")
    return PosteriorResult(names, chain, lp, chain.mean(axis=0),
                           chain.std(axis=0, ddof=1) if len(chain) > 1 else np.full(p, np.nan),
                           np.quantile(chain, 0.025, axis=0), np.quantile(chain, 0.975, axis=0), acceptance,
                           tau, reliable, walkers, done, burn, thin, rule, evaluations, moves_text, seed,
                           warnings=warnings, screen_from=scr.from_step if scr.coef is not None else None,
                           screened=scr.screened,
                           screen_confirmed=scr.confirmed / scr.passed if scr.passed else math.nan)


def jacobian_covariance(res: FitResult) -> np.ndarray | None:
    """(P, P) covariance of the fit from its std and correlation; None where a parameter is unidentifiable."""
    if not np.all(res.identifiable) or not np.all(np.isfinite(res.std)):
        return None
    return np.outer(res.std, res.std) * np.asarray(res.correlation, float)


def _settle_plan(measurements: Sequence[Item], names: tuple[str, ...], fit_result: FitResult, model,
                 opts: SimulationOptions, cache: Path | None) -> tuple[Settle, int]:
    """The settled cycles at the least-squares point (``predict.settle_plan``) and the designs
    simulated for them: kept in ``cache`` (a record beside the evaluated points), so that a resumed
    run simulates nothing."""
    ident = Evaluator(measurements, names, model, opts, None, fit_result.use, fit_result.elements).ident + ":settle"
    theta = [float(v) for v in fit_result.best]
    if cache is not None and cache.is_file():
        for line in cache.read_text(encoding="utf-8").splitlines():
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                continue
            if rec.get("id") == ident and rec.get("theta") == theta:
                return Settle(tuple(rec["cycles"])), 0
    plan_ = settle_plan(measurements, names, theta, model, opts, fit_result.use, fit_result.elements)
    if cache is not None:
        cache.parent.mkdir(parents=True, exist_ok=True)
        with open(cache, "a", encoding="utf-8") as f:
            f.write(json.dumps({"id": ident, "theta": theta, "cycles": list(plan_.cycles)}) + "\n")
    return plan_, plan_.planned


def posterior(measurements: Sequence[Item], names: Sequence[str], fit_result: FitResult, *, model=None,
              options: SimulationOptions | None = None, cache: Path | None = None, walkers: int | None = None,
              samples: int | None = DEFAULT_SAMPLES, steps: int | None = None, seed: int = 0,
              screen: bool = True, settle: bool = True,
              progress: Callable[[str], None] | None = None) -> PosteriorResult:
    """The posterior of ``names`` given ``measurements`` (thrust measurements and shape series, as
    the fit took them), around the least-squares ``fit_result``.

    Uniform priors on FIT_PARAMETERS' [low, high]; log L = -1/2 sum r^2 with r the Objective's
    weighted residuals of the Evaluator's predictions (the fit's, same ``cache``: the sampler's
    points are kept for a resume). See the module docstring. ``screen``: delayed acceptance;
    ``settle``: settled cycles (``predict.Settle``, chosen at the least-squares point); False for
    either: every proposal simulated, every design for the options' cycles."""
    names = tuple(names)
    params = [FIT_PARAMETERS[n] for n in names]
    check_settings(len(names), walkers, samples, steps)
    # the observation blocks the fit weighed (thrust, profile, shape, tip angle): the likelihood weighs the same
    objective = Objective(measurements, fit_result.use)
    opts = options or SimulationOptions()
    plan_, planned = _settle_plan(measurements, names, fit_result, model, opts, cache) if settle else (None, 0)
    ev = Evaluator(measurements, names, model, opts, cache, fit_result.use, fit_result.elements, plan_)
    before = ev.simulations - planned

    def log_likelihood(thetas: np.ndarray) -> np.ndarray:
        return np.array([objective.residuals(p) for p in ev(thetas)])  # (K, R): log L = -1/2 sum r^2

    width = np.where(np.isfinite(fit_result.std), fit_result.std, 0.1 * np.array([p.scale for p in params]))
    cov = jacobian_covariance(fit_result)
    if cov is None:
        log.warning("posterior: the fit could not separate %s; the posterior spreads along what the data leave "
                    "free, within the prior's bounds", ", ".join(names))
    res = sample(log_likelihood, [p.low for p in params], [p.high for p in params], fit_result.best, names=names,
                 width=width, cov=cov, walkers=walkers, samples=samples, steps=steps, seed=seed, screen=screen,
                 progress=progress)
    res.simulations = ev.simulations - before
    if ev.settle is not None:
        res.settle = {"cycles": [c if c is not None else opts.cycles for c in ev.settle.cycles],
                      "short": ev.settle.short, "fallbacks": ev.settle.fallbacks}
    return res
