"""The model's prediction of every observation for many parameter sets, in one simulate batch.

Items are thrust measurements (``data.Measurement``) and shape series (``shape_data.ShapeSeries``);
each is simulated once per parameter set, and the last simulated cycle gives its entries of the
observation vector (``observations.layout``):

- thrust: the last cycle's mean, or for a rig file the last cycle at the used samples' phases,
  averaged as the rig averages them (linear interpolation in phase);
- profile: those same interpolated samples, averaged per phase bin, less their mean;
- shape and tip angle: the last cycle, repeated with the stroke's period, set at the series' frame
  times ``t`` at phase (t - t0) / period, t0 the video time at which a stroke began. The model's
  node positions are interpolated in phase by a periodic cubic spline (100 samples per cycle
  would leave a linear interpolation ~1 mm off at the tip during a 0.1 s rise) and in arc length
  linearly between the chain's nodes (exact: the chain is straight between its springs). t0 is
  the series' ``offset_s`` when it records one, otherwise a nuisance parameter profiled out at
  every parameter set: the best of OFFSET_GRID offsets over one period, refined by Gauss-Newton to
  machine precision (the profiled residuals are then smooth in the parameters, and their Jacobian
  is the one of the parameters with the offset's direction projected out, which gives the
  parameters' marginal covariance).
"""

from __future__ import annotations

import dataclasses
import logging
import math
from typing import Any, Sequence

import numpy as np

from featherstar.calibrate.data import Measurement
from featherstar.calibrate.observations import Item, Layout, layout, profile_mask, series_kind, shape_mask, tip_mask
from featherstar.calibrate.parameters import FIT_PARAMETERS
from featherstar.calibrate.shape.data import ShapeSeries
from featherstar.errors import SimulationDiverged
from featherstar.feather import FeatherParams, SimulationOptions, simulate
from featherstar.feather.params import DEFAULT_ELEMENTS

log = logging.getLogger(__name__)

#: Offsets tried over one period before the Gauss-Newton refinement of a series' stroke start.
OFFSET_GRID = 96
#: Gauss-Newton steps on the offset (it converges in 3-5 from the grid's best).
OFFSET_ITERATIONS = 25


def _designs(measurements: Sequence[Item], names: Sequence[str], thetas: np.ndarray, model,
             elements: int = DEFAULT_ELEMENTS):
    feathers, strokes = [], []
    for theta in thetas:
        for m in measurements:
            f = FeatherParams.from_mm(m.width_mm, m.length_mm, elements=elements)
            if model is not None:
                f = model.apply_feather(f)
            # Field names chosen at run time (FIT_PARAMETERS, float fields of FeatherParams): no static
            # type can name them, and dataclasses.replace checks them and their values at run time.
            changes: dict[str, Any] = {FIT_PARAMETERS[n].field: float(v) * FIT_PARAMETERS[n].si
                                       for n, v in zip(names, theta)}
            f = dataclasses.replace(f, **changes)
            feathers.append(f)
            strokes.append(m.stroke)
    return feathers, strokes


@dataclasses.dataclass(frozen=True)
class Cycle:
    """One design's last simulated cycle, in ascending phase.

    Attributes: frac (S,) phase [fraction of the period]; thrust (S,) [N]; nodes (S, N + 2, 2)
    [m] the chain's points (pivot, springs, tip); node_s (N + 2,) their arc length [m]; period [s].
    """

    frac: np.ndarray
    thrust: np.ndarray
    nodes: np.ndarray
    node_s: np.ndarray
    period: float


def _cycles(ds, feathers: Sequence[FeatherParams], opts: SimulationOptions) -> list[Cycle]:
    per = opts.samples_per_cycle
    return _cycles_of(np.asarray(ds.thrust.values)[:, -per:], np.asarray(ds.phase.values)[:, -per:],
                      np.asarray(ds.shape.values), np.asarray(ds.period.values), feathers)


def _cycles_of(thrust: np.ndarray, phase: np.ndarray, shape: np.ndarray, period: np.ndarray,
               feathers: Sequence[FeatherParams]) -> list[Cycle]:
    """Cycles from the last period's thrust and phase (D, S), node positions (D, S, >= N + 2, 2), periods (D,)."""
    out = []
    for d, f in enumerate(feathers):
        frac = phase[d] - np.floor(phase[d])
        order = np.argsort(frac)
        le = f.element_length
        node_s = np.concatenate([[0.0], 0.5 * le + le * np.arange(f.elements), [f.elements * le]])
        out.append(Cycle(frac[order], thrust[d][order], shape[d][order][:, : f.elements + 2], node_s,
                         float(period[d])))
    return out


def _at_samples(m: Measurement, c: Cycle) -> np.ndarray:
    """The model's thrust [N] at the rig samples' phases (K,)."""
    phases = m.phases if m.phases is not None else np.zeros(0)
    return np.interp(phases, c.frac, c.thrust, period=1.0)


def _arc(node_s: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index i and weight w with position(s) = (1 - w) node[i] + w node[i + 1], s clipped to the chain."""
    s = np.clip(s, 0.0, node_s[-1])
    i = np.clip(np.searchsorted(node_s, s, side="right") - 1, 0, node_s.size - 2)
    w = (s - node_s[i]) / (node_s[i + 1] - node_s[i])
    return i, w


class SeriesModel:
    """The model's centreline and tip angle at any video time, for one series and one design."""

    def __init__(self, series: ShapeSeries, cycle: Cycle):
        from scipy.interpolate import CubicSpline

        self.series, self.cycle = series, cycle
        x = np.append(cycle.frac, cycle.frac[0] + 1.0)
        y = np.concatenate([cycle.nodes, cycle.nodes[:1]])
        self.spline = CubicSpline(x, y, axis=0, bc_type="periodic")
        self.dspline = self.spline.derivative()
        self.start = float(cycle.frac[0])
        self.period = cycle.period
        k = series.time_s.size
        if series.s_m is not None:
            self.idx, self.w = _arc(cycle.node_s, series.s_m)
        tip = series.tip_s_m if series.tip_s_m is not None else \
            np.broadcast_to(cycle.node_s[-2:], (k, 2))
        self.tip_idx, self.tip_w = _arc(cycle.node_s, tip)
        self.tip_s_typical = np.median(tip, axis=0)  # for drawing at other times

    def _phase(self, offset, times):
        ph = (np.asarray(times)[None, :] - np.atleast_1d(offset)[:, None]) / self.period
        return self.start + np.mod(ph - self.start, 1.0)

    @staticmethod
    def _take(nodes, idx, w):
        """nodes (G, K, N + 2, 2), idx/w (K, M) -> (G, K, M, 2)."""
        k = np.arange(idx.shape[0])[:, None]
        a = nodes[:, k, idx]
        b = nodes[:, k, idx + 1]
        return (1 - w)[None, ..., None] * a + w[None, ..., None] * b

    def centreline(self, offset: float, time: float) -> np.ndarray:
        """(N + 2, 2) the model's chain points [m] at video time ``time`` for stroke start ``offset``."""
        return self.spline(self._phase(np.array([offset]), np.array([time]))[0, 0])

    def points(self, offset, times=None, derivative=False):
        """(G, K, M, 2) centreline points [m] (and their d/d offset) at ``offset`` (G,) [s]."""
        t = self.series.time_s if times is None else times
        ph = self._phase(offset, t)
        p = self._take(self.spline(ph), self.idx, self.w)
        if not derivative:
            return p
        return p, -self._take(self.dspline(ph), self.idx, self.w) / self.period

    def tip(self, offset, times=None, derivative=False):
        """(G, K) tip angle [rad] (and d/d offset) at ``offset`` (G,) [s]."""
        t = self.series.time_s if times is None else times
        ph = self._phase(offset, t)
        idx, w = (self.tip_idx, self.tip_w) if times is None else \
            _arc(self.cycle.node_s, np.broadcast_to(self.tip_s_typical, (len(t), 2)))
        p = self._take(self.spline(ph), idx, w)
        d = p[..., 1, :] - p[..., 0, :]
        ang = np.arctan2(d[..., 1], d[..., 0])
        if not derivative:
            return ang
        dp = -self._take(self.dspline(ph), idx, w) / self.period
        dd = dp[..., 1, :] - dp[..., 0, :]
        return ang, (d[..., 0] * dd[..., 1] - d[..., 1] * dd[..., 0]) / (d[..., 0] ** 2 + d[..., 1] ** 2)

    def _block(self, kind, offset, derivative):
        if kind == "shape":
            ok = shape_mask(self.series)
            out = self.points(offset, derivative=derivative)
            return tuple(v[:, ok] for v in out) if derivative else out[:, ok]
        ok = tip_mask(self.series)
        out = self.tip(offset, derivative=derivative)
        return tuple(v[:, ok] for v in out) if derivative else out[:, ok]

    def fit_offset(self, kind: str, measured: np.ndarray, sigma: np.ndarray) -> tuple[float, np.ndarray]:
        """The stroke start [s] that minimises the series' weighted residuals, and the prediction there."""
        def resid(pred):
            e = pred - measured
            if kind == "tip_angle":
                e = np.angle(np.exp(1j * e))
            return e / sigma

        if self.series.offset_s is not None:
            o = float(self.series.offset_s)
            pred = self._block(kind, np.array([o]), False)[0]
            return o, measured + resid(pred) * sigma
        grid = np.arange(OFFSET_GRID) * self.period / OFFSET_GRID
        r = resid(self._block(kind, grid, False))
        o = float(grid[int(np.argmin(np.sum(r ** 2, axis=-1)))])
        cost = math.inf
        for _ in range(OFFSET_ITERATIONS):
            pred, dpred = self._block(kind, np.array([o]), True)
            r = resid(pred[0])
            c = float(np.sum(r ** 2))
            j = dpred[0] / sigma
            jj = float(j @ j)
            if jj == 0:
                break
            step = -float(j @ r) / jj
            o_new = o + step
            r_new = resid(self._block(kind, np.array([o_new]), False)[0])
            c_new = float(np.sum(r_new ** 2))
            while c_new > c and abs(step) > 1e-14 * self.period:  # backtrack
                step *= 0.5
                o_new = o + step
                r_new = resid(self._block(kind, np.array([o_new]), False)[0])
                c_new = float(np.sum(r_new ** 2))
            if c_new > c:
                break
            o, cost = o_new, c_new
            if abs(step) < 1e-13 * self.period or cost == 0:
                break
        o = float(np.mod(o, self.period))
        pred = self._block(kind, np.array([o]), False)[0]
        return o, measured + resid(pred) * sigma


def _reduce(ds, measurements: Sequence[Item], count: int, opts: SimulationOptions,
            lay: Layout | None = None, feathers: Sequence[FeatherParams] | None = None) -> np.ndarray:
    """(count, R) predicted observations from a batch Dataset of ``count`` x len(measurements) designs."""
    lay = lay if lay is not None else layout(measurements)
    if feathers is None:
        feathers = [FeatherParams.from_mm(m.width_mm, m.length_mm) for m in measurements] * count
    return _observe(_cycles(ds, feathers, opts), np.asarray(ds.mean_thrust.values), measurements, count, lay)


def _observe(cycles: Sequence[Cycle], mean_thrust: np.ndarray, measurements: Sequence[Item], count: int,
             lay: Layout) -> np.ndarray:
    """(count, R) predicted observations from each design's last cycle and its mean thrust [N]
    (count x len(measurements) designs, parameter set by parameter set)."""
    n = len(measurements)
    out = np.empty((count, lay.measured.size))
    for d in range(count * n):
        t, i = divmod(d, n)
        m, c, sl = measurements[i], cycles[d], lay.slices[i]
        if isinstance(m, Measurement):
            at = _at_samples(m, c) if m.phases is not None else None
            if "thrust" in sl:
                out[t, sl["thrust"]] = float(mean_thrust[d]) if at is None else float(at.mean())
            if "profile" in sl and at is not None and m.profile_bin is not None and m.profile_dev_N is not None:
                nb = m.profile_dev_N.size
                cnt = np.bincount(m.profile_bin, minlength=nb).astype(float)
                with np.errstate(invalid="ignore", divide="ignore"):
                    dev = np.bincount(m.profile_bin, at, minlength=nb) / cnt - at.mean()
                out[t, sl["profile"]] = dev[profile_mask(m)]
        else:
            kind = series_kind(m, lay.use)
            if kind is not None and kind in sl:
                s = sl[kind]
                _, pred = SeriesModel(m, c).fit_offset(kind, lay.measured[s], lay.sigma[s])
                out[t, s] = pred
    return out


@dataclasses.dataclass
class Settle:
    """Settled cycles (the posterior's shortcut, ``settle_plan``): per item the stroke periods its
    designs run (None: the options' cycles), and how often the guard sent a design back to all
    of them (``fallbacks``, of ``short`` designs run short).

    A design whose cycle means converge within a few periods (a hold in which the chain comes to
    rest makes every period start almost where the last one did) has, after k periods, the last
    period of a run of ``cycles`` to far below its noise. Each short run is checked where it ran:
    from its last three periods, the change still to come is bounded by the geometric tail
    d_k rho / (1 - rho) (d_k the last change of the cycle mean, and for a rig file's phase samples
    of the whole period's thrust; rho the ratio of the last two changes, at least
    SETTLE_RATIO_FLOOR); above SETTLE_TOLERANCE x the item's smallest sigma, or with rho >=
    SETTLE_RATIO_MAX, the design is rerun with every period. Shape series always run every period
    (only the last period's shape is recorded, so its change cannot be checked).
    """

    cycles: tuple[int | None, ...]
    short: int = 0
    fallbacks: int = 0
    planned: int = 0  # designs ``settle_plan`` simulated to choose the cycles

    @property
    def active(self) -> bool:
        return any(c is not None for c in self.cycles)

    def key(self) -> list:
        """What the shortcut adds to an evaluation cache's key (the cycles per item and the tolerance)."""
        return ["settle", list(self.cycles), SETTLE_TOLERANCE]


#: Settled cycles (``Settle``): the bound on the change still to come, as a fraction of an item's
#: smallest observation sigma (its effect on log L is at most this x sum |r|); the factor below it
#: that the reference point must reach (the shortcut is chosen there, and used a few sigma away);
#: the fewest periods run; the floor on and the largest accepted ratio of successive changes.
SETTLE_TOLERANCE = 1e-4
SETTLE_MARGIN = 10.0
SETTLE_MIN_CYCLES = 3
SETTLE_RATIO_FLOOR = 0.1
SETTLE_RATIO_MAX = 0.5
#: The settled items share one count of periods, at most this fraction of the cycles (the others run all).
SETTLE_MAX_FRACTION = 0.6


def _tail(changes: np.ndarray) -> float:
    """Bound on the change still to come after a sequence whose last two changes are ``changes`` (2,) (>= 0)."""
    d0, d1 = float(changes[0]), float(changes[1])
    if d1 == 0.0:
        return 0.0
    rho = max(d1 / d0 if d0 > 0 else math.inf, SETTLE_RATIO_FLOOR)
    return math.inf if rho >= SETTLE_RATIO_MAX else d1 * rho / (1.0 - rho)


def _settle_bound(cycle_thrust: np.ndarray, thrust: np.ndarray | None, per: int, k: int) -> float:
    """The change still to come [N] after period k (>= 3) of a design: its cycle means (>= k,)
    and, where its item reads the period's samples, its thrust samples (>= k * per,)."""
    bound = _tail(np.abs(np.diff(cycle_thrust[k - 3:k])))
    if thrust is not None:
        w = thrust[(k - 3) * per:k * per].reshape(3, per)
        bound = max(bound, _tail(np.max(np.abs(np.diff(w, axis=0)), axis=1)))
    return bound


def _item_sigma(lay: Layout) -> np.ndarray:
    """Each item's smallest observation sigma (inf where it has no observation)."""
    return np.array([min((float(np.min(lay.sigma[sl])) for sl in slices.values() if lay.sigma[sl].size),
                         default=math.inf) for slices in lay.slices])


def settle_plan(measurements: Sequence[Item], names: Sequence[str], theta, model=None,
                options: SimulationOptions | None = None, use: Sequence[str] | None = None,
                elements: int = DEFAULT_ELEMENTS) -> Settle:
    """The settled cycles of each item (``Settle``), chosen at ``theta`` (the least-squares point)
    from one run of every period: the fewest periods k (SETTLE_MIN_CYCLES or more, below the
    options' cycles) after which the guard's bound and the actual difference from the last
    period are both within SETTLE_TOLERANCE / SETTLE_MARGIN of the item's sigma; then every item
    whose k is at most SETTLE_MAX_FRACTION x cycles runs the largest such k, the others (None) all."""
    from featherstar.feather import layout as kernel_layout
    from featherstar.feather.simulate import run_kernel

    opts = options or SimulationOptions()
    if model is not None:
        opts = model.apply_options(opts)
    lay = layout(measurements, use)
    if opts.cycles <= SETTLE_MIN_CYCLES:
        return Settle((None,) * len(measurements))
    feathers, strokes = _designs(measurements, names, np.atleast_2d(np.asarray(theta, float)), model, elements)
    if len({f.elements for f in feathers}) > 1:
        return Settle((None,) * len(measurements))
    raw = run_kernel(feathers, strokes, opts)
    if np.any(raw["status"]):
        return Settle((None,) * len(measurements))
    per, total = opts.samples_per_cycle, opts.cycles
    sigma = _item_sigma(lay)
    out: list[int | None] = []
    for i, m in enumerate(measurements):
        chosen = None
        if isinstance(m, Measurement) and math.isfinite(sigma[i]):
            ct = raw["cycle_thrust"][i]
            thrust = raw["samples"][i, :, kernel_layout.OUT_THRUST] if m.phases is not None else None
            limit = SETTLE_TOLERANCE / SETTLE_MARGIN * sigma[i]
            for k in range(SETTLE_MIN_CYCLES, total):
                err = abs(ct[k - 1] - ct[-1])
                if thrust is not None:
                    err = max(err, float(np.max(np.abs(thrust[(k - 1) * per:k * per] - thrust[-per:]))))
                if err <= limit and _settle_bound(ct, thrust, per, k) <= limit:
                    chosen = k
                    break
        out.append(chosen)
    # one short count for all (the largest one needs, SETTLE_MAX_FRACTION of the cycles at most):
    # two kernel batches per evaluation, not one per count, each large enough for every thread
    level = max((k for k in out if k is not None and k <= SETTLE_MAX_FRACTION * total), default=None)
    return Settle(tuple(level if k is not None and level is not None and k <= level else None for k in out),
                  planned=len(feathers))


def _predict_settled(measurements: Sequence[Item], feathers: list[FeatherParams], strokes: list, count: int,
                     opts: SimulationOptions, lay: Layout, settle: Settle) -> np.ndarray:
    """``predict``'s observations with settled cycles: designs grouped by their periods, one kernel
    batch per group (arrays, no Dataset), short designs the guard refuses rerun with every period."""
    from featherstar.feather import layout as kernel_layout
    from featherstar.feather.kernel import DIVERGED_RATE
    from featherstar.feather.simulate import run_kernel
    from featherstar.feather.statics import node_positions

    n, per, total = len(measurements), opts.samples_per_cycle, opts.cycles
    sigma = _item_sigma(lay)
    wants = [settle.cycles[d % n] or total for d in range(len(feathers))]
    d_count = len(feathers)
    thrust = np.empty((d_count, per))
    phase = np.empty((d_count, per))
    angle = np.empty((d_count, per))
    nmax = max(f.elements for f in feathers)
    shapes = np.full((d_count, per, nmax + 2, 2), np.nan)
    mean = np.empty(d_count)
    todo = {c: [d for d in range(d_count) if wants[d] == c] for c in sorted(set(wants))}
    redo: list[int] = []
    while todo:
        c, idx = todo.popitem()
        by_n: dict[int, list[int]] = {}
        for d in idx:
            by_n.setdefault(feathers[d].elements, []).append(d)
        for group in by_n.values():
            raw = run_kernel([feathers[d] for d in group], [strokes[d] for d in group], dataclasses.replace(opts,
                                                                                                             cycles=c))
            for j, d in enumerate(group):
                if raw["status"][j]:
                    raise SimulationDiverged(f"design {d} ({feathers[d]}, {strokes[d]}) diverged: the state became "
                                             f"non-finite or exceeded {DIVERGED_RATE} rad/s")
                samples = raw["samples"][j]
                if c < total:
                    settle.short += 1
                    m = measurements[d % n]
                    wave = samples[:, kernel_layout.OUT_THRUST] if isinstance(m, Measurement) and \
                        m.phases is not None else None
                    if not _settle_bound(raw["cycle_thrust"][j], wave, per, c) <= SETTLE_TOLERANCE * sigma[d % n]:
                        settle.fallbacks += 1
                        redo.append(d)
                        continue
                f = feathers[d]
                thrust[d] = samples[-per:, kernel_layout.OUT_THRUST]
                phase[d] = samples[-per:, kernel_layout.OUT_TIME] / strokes[d].period
                angle[d] = samples[-per:, kernel_layout.OUT_ANGLE]
                shapes[d, :, : f.elements + 2] = node_positions(raw["shapes"][j], f.element_length, angle[d])
                mean[d] = raw["cycle_thrust"][j][-1]
        if not todo and redo:
            todo, redo = {total: redo}, []
    period = np.array([s.period for s in strokes])
    return _observe(_cycles_of(thrust, phase, shapes, period, feathers), mean, measurements, count, lay)


def predict(measurements: Sequence[Item], names: Sequence[str], thetas, model=None,
            options: SimulationOptions | None = None, use: Sequence[str] | None = None,
            elements: int = DEFAULT_ELEMENTS, settle: Settle | None = None) -> np.ndarray:
    """Predicted observations (len(thetas), R) for parameter sets ``thetas`` (rows of values of
    ``names`` in their edge units), on top of ``model`` (a Model or None); R and the order of the
    entries as ``observations.layout(measurements, use)`` (a list of thrust measurements alone:
    one thrust [N] per measurement, as before shapes were accepted).

    One simulate batch for all; a set whose simulation diverges gets NaN (the others are rerun).
    ``elements``: the chain's N for every design. ``settle``: settled cycles (``Settle``, from
    ``settle_plan``; its counters are updated), or None: every design runs the options' cycles.
    """
    thetas = np.atleast_2d(np.asarray(thetas, float))
    opts = options or SimulationOptions()
    if model is not None:
        opts = model.apply_options(opts)
    lay = layout(measurements, use)
    feathers, strokes = _designs(measurements, names, thetas, model, elements)
    try:
        if settle is not None and settle.active:
            return _predict_settled(measurements, feathers, strokes, len(thetas), opts, lay, settle)
        return _reduce(simulate(feathers, strokes, opts), measurements, len(thetas), opts, lay, feathers)
    except SimulationDiverged as exc:
        if len(thetas) == 1:
            log.warning("calibrate: parameters %s diverged (%s)", dict(zip(names, thetas[0])), exc)
            return np.full((1, lay.measured.size), np.nan)
        return np.vstack([predict(measurements, names, t[None], model, options, use, elements, settle)
                          for t in thetas])


def model_cycles(measurements: Sequence[Item], names: Sequence[str], theta, model=None,
                 options: SimulationOptions | None = None, elements: int = DEFAULT_ELEMENTS) -> list[Cycle]:
    """Per item, the model's last cycle at ``theta`` (edge units)."""
    opts = options or SimulationOptions()
    if model is not None:
        opts = model.apply_options(opts)
    feathers, strokes = _designs(measurements, names, np.atleast_2d(np.asarray(theta, float)), model, elements)
    return _cycles(simulate(feathers, strokes, opts), feathers, opts)


def last_cycles(measurements: Sequence[Item], names: Sequence[str], theta, model=None,
                options: SimulationOptions | None = None,
                elements: int = DEFAULT_ELEMENTS) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per measurement, the model's last cycle at ``theta``: (phase fraction ascending, thrust [N])."""
    return [(c.frac, c.thrust) for c in model_cycles(measurements, names, theta, model, options, elements)]


@dataclasses.dataclass(frozen=True)
class SeriesFit:
    """A series against the model at one parameter set: the block it feeds, the stroke start
    ``offset_s`` [s] (fitted or the file's), the period [s] and the SeriesModel for drawing."""

    series: ShapeSeries
    kind: str
    offset_s: float
    fitted_offset: bool
    period_s: float
    model: SeriesModel


def series_fits(measurements: Sequence[Item], names: Sequence[str], theta, model=None,
                options: SimulationOptions | None = None, use: Sequence[str] | None = None,
                elements: int = DEFAULT_ELEMENTS) -> list[SeriesFit]:
    """Every shape series of ``measurements`` at ``theta`` with its stroke start (for figures and the summary)."""
    lay = layout(measurements, use)
    chosen: list[tuple[ShapeSeries, dict[str, slice]]] = [(m, sl) for m, sl in zip(measurements, lay.slices)
              if isinstance(m, ShapeSeries) and series_kind(m, lay.use) in sl]
    if not chosen:
        return []
    cycles = model_cycles([m for m, _ in chosen], names, theta, model, options, elements)
    out = []
    for (m, sl), c in zip(chosen, cycles):
        kind = series_kind(m, lay.use)
        if kind is not None:
            sm = SeriesModel(m, c)
            o, _ = sm.fit_offset(kind, lay.measured[sl[kind]], lay.sigma[sl[kind]])
            out.append(SeriesFit(m, kind, o, m.offset_s is None, c.period, sm))
    return out
