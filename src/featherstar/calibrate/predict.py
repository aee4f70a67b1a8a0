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
    thrust = np.asarray(ds.thrust.values)[:, -per:]
    phase = np.asarray(ds.phase.values)[:, -per:]
    shape = np.asarray(ds.shape.values)
    period = np.asarray(ds.period.values)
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
    n = len(measurements)
    lay = lay if lay is not None else layout(measurements)
    if feathers is None:
        feathers = [FeatherParams.from_mm(m.width_mm, m.length_mm) for m in measurements] * count
    cycles = _cycles(ds, feathers, opts)
    out = np.empty((count, lay.measured.size))
    for d in range(count * n):
        t, i = divmod(d, n)
        m, c, sl = measurements[i], cycles[d], lay.slices[i]
        if isinstance(m, Measurement):
            at = _at_samples(m, c) if m.phases is not None else None
            if "thrust" in sl:
                out[t, sl["thrust"]] = float(np.mean(ds.mean_thrust.values[d])) if at is None else float(at.mean())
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


def predict(measurements: Sequence[Item], names: Sequence[str], thetas, model=None,
            options: SimulationOptions | None = None, use: Sequence[str] | None = None,
            elements: int = DEFAULT_ELEMENTS) -> np.ndarray:
    """Predicted observations (len(thetas), R) for parameter sets ``thetas`` (rows of values of
    ``names`` in their edge units), on top of ``model`` (a Model or None); R and the order of the
    entries as ``observations.layout(measurements, use)`` (a list of thrust measurements alone:
    one thrust [N] per measurement, as before shapes were accepted).

    One simulate batch for all; a set whose simulation diverges gets NaN (the others are rerun).
    ``elements``: the chain's N for every design.
    """
    thetas = np.atleast_2d(np.asarray(thetas, float))
    opts = options or SimulationOptions()
    if model is not None:
        opts = model.apply_options(opts)
    lay = layout(measurements, use)
    feathers, strokes = _designs(measurements, names, thetas, model, elements)
    try:
        return _reduce(simulate(feathers, strokes, opts), measurements, len(thetas), opts, lay, feathers)
    except SimulationDiverged as exc:
        if len(thetas) == 1:
            log.warning("calibrate: parameters %s diverged (%s)", dict(zip(names, thetas[0])), exc)
            return np.full((1, lay.measured.size), np.nan)
        return np.vstack([predict(measurements, names, t[None], model, options, use, elements) for t in thetas])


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
