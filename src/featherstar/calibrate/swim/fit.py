"""Fit the robot body's drag (and optionally added mass) to measured swim trajectories, holding
the feather model fixed.

Parameters (``SWIM_PARAMETERS``) are **scales on the body's values** (the robot file's
``[body]``, or a model file's ``[body]`` when given): the body swims along its z axis (the
thrust axis; index 2 of BodyParams' 6-vectors, which Fossen's order calls heave), so
``axial_drag`` scales linear_damping[2] and quadratic_damping[2] together (at
50 mm/s the quadratic term is ~150x the linear one, and one trajectory cannot separate them);
``lateral_drag`` indices 0, 1; ``rotational_drag`` 3-5; ``axial_added_mass``,
``lateral_added_mass``, ``rotational_added_mass`` the same indices of added_mass. Bounds 0.05-20
(a C_d from 0.05 to 20 on the preset's C_d = 1 estimate).

Per trajectory f the residuals compare the measured positions (and heading, if any) with the
simulated swim (``featherstar.swim.swim``, from rest at the start attitude) at swim times
s_i = (t_i - t_first) + tau_f, where tau_f, the swim time of the first tracked sample (unknown:
the camera's clock is not the robot's), is fitted with the physics (``time_origin="fit"``;
``"known"``: s_i = t_i). Before the swim starts (s < 0) the robot rests at its start pose. The
simulated trajectory is interpolated as a cubic Hermite spline of its positions and velocities
(error ~ a dt^4, far below a camera's noise), so any frame rate and dropped frames are fine.
The camera's origin is unknown too: per observed axis the mean difference is removed (a
translation, profiled out exactly: it is linear); with ``align="rotation"`` (both x and y
observed) also a rotation of the camera about the vertical (2-D Procrustes, closed form). The
heading's constant offset (how the marker sits on the body) is removed the same way.

Steps as ``calibrate feather`` (calibrate/fit.py): a coarse scan of the physics parameters'
scan values (each point: one swim per trajectory, tau_f by a grid over its bounds on the same
swim, free), ``scipy.optimize.least_squares`` (trf, within bounds) from the best and a second
basin's point, the Jacobian by forward differences. The swim simulator runs one configuration
per call (it is not batched), so a Jacobian costs P + 1 swims per trajectory (P physics
parameters); the offsets' columns reuse the unperturbed swim (no simulation). Covariance
(J^T J)^-1 with the data's noise as absolute weights (estimated from the positions' third
differences unless given, ``swim_data.noise_sigma``); unidentifiable: singular values of the
scaled Jacobian below RANK_TOLERANCE of the largest (the parameters in their null vectors are
named) or |correlation| > CORRELATION_LIMIT: named, no value.

Every evaluated swim is kept in ``cache`` (one .npz per swim, keyed by the robot, options,
model, configuration, controller and parameters), so an interrupted fit resumes without re-simulating.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import math
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from featherstar.calibrate.least_squares import (
    MAX_EVALUATIONS,
    LeastSquaresResult,
    checked_start,
    identifiability,
    multistart,
    pick_starts,
)
from featherstar.calibrate.parameters import parse_names
from featherstar.calibrate.swim.data import SwimTrajectory
from featherstar.calibrate.swim.parameters import ALIASES, ALIGNS, SWIM_PARAMETERS, TIME_ORIGINS

log = logging.getLogger(__name__)

#: Relative forward-difference step of a scale: the swim's fixed-step RK4 is deterministic (its
#: difference noise is round-off, ~1e-13), so the step only has to be small against curvature.
FD_STEP = 1e-4
#: Step of a time offset's difference [s] (the interpolant is C1 in time).
OFFSET_STEP = 1e-5
#: Grid spacing of the time offsets in the scan [s] (refined tenfold around the best).
OFFSET_GRID_S = 0.1


def parse_swim_fit(text: str) -> tuple[str, ...]:
    """``--fit axial_drag,axial_added_mass`` -> names; ValueError naming an unknown one."""
    return parse_names(text, SWIM_PARAMETERS, ALIASES)


@dataclasses.dataclass(frozen=True)
class SwimFitOptions:
    """How the trajectories are simulated and compared.

    Attributes:
        mode, start, thrust, servo, buoyancy_centre, feather_drag, feathers, dt: as ``featherstar swim``
            (``featherstar.swim.SwimOptions``), the same for every trajectory.
        time_origin: ``fit`` (each file's start offset is fitted) or ``known`` (file time = swim time).
        max_offset_s: the latest swim time of a file's first sample [s] (``fit``); the swims run
            this much longer than the longest file.
        align: ``translation`` (the camera's origin is unknown) or ``rotation`` (also its rotation
            about the vertical; needs x and y observed).
    """

    mode: str = "free"
    start: str | None = None
    thrust: str = "mean"
    servo: bool = False
    buoyancy_centre: tuple[float, float, float] | None = None
    feather_drag: str = "quasi-steady"
    feathers: str = "tables"
    dt: float | None = None
    time_origin: str = "fit"
    max_offset_s: float = 5.0
    align: str = "translation"

    def __post_init__(self) -> None:
        from featherstar.errors import require_choice, require_nonnegative

        require_choice("--time-origin", self.time_origin, TIME_ORIGINS)
        require_choice("--align", self.align, ALIGNS)
        require_nonnegative("--max-offset", self.max_offset_s, "s")


def body_with(base, names: Sequence[str], theta: Sequence[float]):
    """``base`` (BodyParams) with the fitted scales ``theta`` (P,) applied to their components."""
    vectors = {k: np.array(getattr(base, k), float) for k in ("added_mass", "linear_damping", "quadratic_damping")}
    for n, v in zip(names, theta):
        p = SWIM_PARAMETERS[n]
        for k in p.keys:
            vectors[k][list(p.indices)] *= float(v)
    return dataclasses.replace(base, **{k: tuple(float(x) for x in v) for k, v in vectors.items()})


def configuration_for(robot, traj: SwimTrajectory):
    """The Configuration of ``traj`` on ``robot`` with every layer's stroke set to its controller
    (the robot file's amplitude and ramp shape kept). ValueError for a bad configuration string."""
    from featherstar.robot.configuration import Configuration

    rise, fall, hold = traj.controller
    layers = tuple(dataclasses.replace(layer, stroke=dataclasses.replace(layer.stroke, rise=rise, fall=fall, hold=hold))
                   for layer in robot.layers)
    try:
        return Configuration.parse(dataclasses.replace(robot, layers=layers), traj.configuration)
    except ValueError as exc:
        raise ValueError(f"data file {traj.path!r}: {exc}") from None


@dataclasses.dataclass(frozen=True)
class SimTrack:
    """A simulated swim sampled every step: t (m,) [s], position, velocity (m, 3) [m, m/s] world,
    heading (m,) [rad] (thrust axis azimuth, unwrapped); ``ok`` False when it diverged."""

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    heading: np.ndarray
    ok: bool = True

    def at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position (n, 3), velocity (n, 3), heading (n,) at swim times s (n,) [s]: cubic Hermite
        in position, linear in velocity and heading; the start pose at rest before t[0]."""
        t, p, v = self.t, self.position, self.velocity
        s = np.asarray(s, float)
        sc = np.clip(s, t[0], t[-1])
        i = np.clip(np.searchsorted(t, sc, side="right") - 1, 0, len(t) - 2)
        h = t[i + 1] - t[i]
        u = ((sc - t[i]) / h)[:, None]
        h00 = 2 * u**3 - 3 * u**2 + 1
        h10 = u**3 - 2 * u**2 + u
        h01 = -2 * u**3 + 3 * u**2
        h11 = u**3 - u**2
        pos = h00 * p[i] + h10 * h[:, None] * v[i] + h01 * p[i + 1] + h11 * h[:, None] * v[i + 1]
        vel = (1 - u) * v[i] + u * v[i + 1]
        head = (1 - u[:, 0]) * self.heading[i] + u[:, 0] * self.heading[i + 1]
        before = s < t[0]
        vel[before] = 0.0
        return pos, vel, head


class SwimSimulator:
    """Simulated swims of every trajectory at parameter points ``theta`` (P,), memoised and
    optionally cached on disk (one .npz per swim)."""

    def __init__(self, trajectories: Sequence[SwimTrajectory], names: Sequence[str], robot, model,
                 options: SwimFitOptions, cache: Path | None = None):
        from featherstar.swim.simulate import SwimOptions

        self.trajectories, self.names, self.options, self.cache = list(trajectories), tuple(names), options, cache
        self.model = model
        self.base = robot
        self.configs = [configuration_for(robot, tr) for tr in self.trajectories]
        self.memo: dict[tuple, list[SimTrack]] = {}
        self.simulations = 0
        drag_scale = model.value("drag_scale", 1.0) if model is not None else 1.0
        self.swim_options = []
        for tr in self.trajectories:
            extra = options.max_offset_s if options.time_origin == "fit" else max(0.0, float(tr.time[0]))
            duration = (tr.span + extra if options.time_origin == "fit" else float(tr.time[-1])) + 0.1
            if duration <= 0.1:
                raise ValueError(f"data file {tr.path!r}: with --time-origin known its times must reach past 0 s, "
                                 f"got up to {tr.time[-1]!r} s")
            self.swim_options.append(SwimOptions(
                duration=duration, mode=options.mode, start=options.start, thrust=options.thrust, servo=options.servo,
                buoyancy_centre=options.buoyancy_centre, feather_drag=options.feather_drag, dt=options.dt,
                sample_dt=1e-9, model=model, feather_drag_scale=drag_scale, feathers=options.feathers))
        ident = json.dumps([repr(robot), repr(model.to_dict() if model is not None else None),
                            [repr(dataclasses.replace(o, model=None)) for o in self.swim_options],
                            [str(c) for c in self.configs], [tr.controller for tr in self.trajectories],
                            self.names])
        self.ident = hashlib.sha256(ident.encode()).hexdigest()

    def _one(self, k: int, theta: tuple[float, ...]) -> SimTrack:
        from featherstar.errors import SimulationDiverged
        from featherstar.robot.configuration import Configuration
        from featherstar.swim.simulate import swim

        key = hashlib.sha256(json.dumps([self.ident, k, [repr(v) for v in theta]]).encode()).hexdigest()[:32]
        file = self.cache / f"{key}.npz" if self.cache is not None else None
        if file is not None and file.is_file():
            try:
                with np.load(file) as z:
                    return SimTrack(z["t"], z["position"], z["velocity"], z["heading"], bool(z["ok"]))
            except (OSError, ValueError, KeyError):
                log.warning("calibrate swim: unreadable cache file %s; simulating again", file)
        cfg = self.configs[k]
        robot = dataclasses.replace(cfg.robot, body=body_with(cfg.robot.body, self.names, theta))
        self.simulations += 1
        try:
            ds = swim(Configuration(robot, cfg.attached), self.swim_options[k])
            track = SimTrack(ds["time"].values, ds["position"].values, ds["velocity_world"].values,
                             ds["heading"].values, ds.attrs["stop_reason"] == "end")
        except SimulationDiverged as exc:
            log.warning("calibrate swim: %s", exc)
            track = SimTrack(np.array([0.0, 1.0]), np.zeros((2, 3)), np.zeros((2, 3)), np.zeros(2), False)
        if file is not None:
            from featherstar.io import atomic_path

            with atomic_path(file) as tmp:
                with open(tmp, "wb") as f:
                    np.savez(f, t=track.t, position=track.position, velocity=track.velocity, heading=track.heading,
                             ok=np.array(track.ok))
        return track

    def __call__(self, theta: Sequence[float] | np.ndarray) -> list[SimTrack]:
        key = tuple(float(v) for v in theta)
        if key not in self.memo:
            self.memo[key] = [self._one(k, key) for k in range(len(self.trajectories))]
        return self.memo[key]


def _rotation(a: np.ndarray, b: np.ndarray) -> float:
    """Angle [rad] of the rotation R minimising sum |R a_i - b_i|^2 of centred (n, 2) point sets."""
    return math.atan2(float(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])), float(np.sum(a[:, 0] * b[:, 0]
                                                                                             + a[:, 1] * b[:, 1])))


@dataclasses.dataclass(frozen=True)
class Alignment:
    """Measured vs simulated at the data's times, in the data's frame.

    Attributes:
        swim_time: (n,) [s]; simulated: (n, 3) the simulated positions moved into the data's frame
            (translation, rotation) [m]; sim_velocity: (n, 3) [m/s] likewise rotated;
        residuals: (R,) weighted; rotation: the camera's angle about the vertical [rad] (0 unless aligned).
    """

    swim_time: np.ndarray
    simulated: np.ndarray
    sim_velocity: np.ndarray
    residuals: np.ndarray
    rotation: float


def align(traj: SwimTrajectory, sim: SimTrack, tau: float, options: SwimFitOptions) -> Alignment:
    """Weighted residuals of ``traj`` against ``sim`` with offset ``tau`` [s] (see the module docstring)."""
    if options.time_origin == "fit":
        s = traj.time - traj.time[0] + tau
    else:
        s = traj.time
    pos, vel, head = sim.at(s)
    meas = traj.position
    out_sim = np.full_like(meas, np.nan)
    out_vel = np.full_like(meas, np.nan)
    res: list[np.ndarray] = []
    phi = 0.0
    axes = list(traj.axes)
    if options.align == "rotation" and traj.observed[0] and traj.observed[1]:
        rows = np.isfinite(meas[:, 0]) & np.isfinite(meas[:, 1])
        cm, cs = meas[rows, :2].mean(axis=0), pos[rows, :2].mean(axis=0)
        a, b = meas[rows, :2] - cm, pos[rows, :2] - cs
        phi = _rotation(b, a)  # simulated -> data frame
        c, sn = math.cos(phi), math.sin(phi)
        rot = np.array([[c, -sn], [sn, c]])
        sigma = math.sqrt(0.5 * (traj.sigma[0] ** 2 + traj.sigma[1] ** 2))
        moved = b @ rot.T
        out_sim[:, :2] = (pos[:, :2] - cs) @ rot.T + cm
        out_vel[:, :2] = vel[:, :2] @ rot.T
        res.append(((moved - a) / sigma).ravel())
        axes = [ax for ax in axes if ax == 2]
    for ax in axes:
        ok = np.isfinite(meas[:, ax])
        d = pos[ok, ax] - meas[ok, ax]
        shift = float(d.mean())
        out_sim[:, ax] = pos[:, ax] - shift
        out_vel[:, ax] = vel[:, ax]
        res.append((d - shift) / traj.sigma[ax])
    if traj.heading is not None:
        ok = np.isfinite(traj.heading)
        d = head[ok] - traj.heading[ok]
        res.append((d - d.mean()) / traj.heading_sigma)
    r = np.concatenate(res) if res else np.zeros(0)
    if not sim.ok or not np.all(np.isfinite(r)):
        r = np.full(r.shape, 1e6)
    return Alignment(s, out_sim, out_vel, r, phi)


def translations(traj: SwimTrajectory, options: SwimFitOptions) -> int:
    """Parameters profiled out of ``traj``'s residuals: a translation per observed axis, the heading's
    offset, and a rotation with ``align="rotation"``."""
    n = len(traj.axes) + (1 if traj.heading is not None else 0)
    return n + (1 if options.align == "rotation" and traj.observed[0] and traj.observed[1] else 0)


def offset_bounds(traj: SwimTrajectory, options: SwimFitOptions) -> tuple[float, float]:
    """Bounds [s] of ``traj``'s start offset: the robot may rest for up to half the record before
    it starts, and its first sample may come up to ``max_offset_s`` into the swim."""
    return -0.5 * traj.span, options.max_offset_s


@dataclasses.dataclass
class SwimFitResult(LeastSquaresResult):
    """What the swim fit found and what it could not tell: ``LeastSquaresResult``'s fields (names:
    the physics parameters, scales; best, std, correlation over all_names; simulations: swims
    simulated; reduced_chi_square: sum r^2 / (R - Q - profiled)) and

    Attributes:
        offset_names: one ``start_offset_s`` per file (``fit``) or none; all_names: names +
            offset_names, the order of ``best``, ``std``, ``correlation``.
        alignments: per trajectory the Alignment at ``best``.
    """

    offset_names: tuple[str, ...]
    alignments: list[Alignment]

    @property
    def all_names(self) -> tuple[str, ...]:
        return self.names + self.offset_names


def _best_offsets(trajs, sims, options, lo_hi) -> tuple[np.ndarray, float]:
    """The grid-best start offset of each file on swims ``sims`` and the summed cost: a grid of
    OFFSET_GRID_S over the bounds, then a tenth of that step around its best point."""
    def cost(tr, sim, g):
        return 0.5 * float(np.sum(align(tr, sim, g, options).residuals ** 2))

    taus, total = [], 0.0
    for tr, sim, (lo, hi) in zip(trajs, sims, lo_hi):
        grid = np.linspace(lo, hi, max(2, int(math.ceil((hi - lo) / OFFSET_GRID_S)) + 1))
        costs = [cost(tr, sim, g) for g in grid]
        j = int(np.argmin(costs))
        fine = np.clip(grid[j] + np.linspace(-OFFSET_GRID_S, OFFSET_GRID_S, 21), lo, hi)
        fine_costs = [cost(tr, sim, g) for g in fine]
        k = int(np.argmin(fine_costs))
        taus.append(fine[k])
        total += fine_costs[k]
    return np.array(taus), total


def fit_swim(trajectories: Sequence[SwimTrajectory], names: Sequence[str], robot, *, model=None,
             options: SwimFitOptions | None = None, start: Sequence[float] | None = None, scan: bool = True,
             cache: Path | None = None, max_nfev: int = MAX_EVALUATIONS,
             progress: Callable[[str], None] | None = None) -> SwimFitResult:
    """Fit the scales ``names`` to ``trajectories`` (see the module docstring).

    Args:
        robot: the Robot (featherstar.robot) whose body the scales apply to (a model file's
            ``[body]`` already applied); its feathers and strokes' amplitude and shape are used.
        model: the model file (featherstar.model.Model) for the thrust's feather simulations and
            the feathers' drag scale, held fixed; or None.
        start: start scales (P,) instead of the scan's.
        cache: folder for the swims (resume).
        max_nfev: residual evaluations each local fit may spend; a best fit stopped on it has
            ``converged`` False and ``stopped_at_limit`` True (its swims stay in ``cache``).
    """

    names = tuple(names)
    opts = options or SwimFitOptions()
    trajs = list(trajectories)
    sim = SwimSimulator(trajs, names, robot, model, opts, cache)
    P, F = len(names), len(trajs)
    fit_offsets = opts.time_origin == "fit"
    lo_hi = [offset_bounds(tr, opts) for tr in trajs]
    params = [SWIM_PARAMETERS[n] for n in names]
    low = np.array([p.low for p in params] + ([b[0] for b in lo_hi] if fit_offsets else []))
    high = np.array([p.high for p in params] + ([b[1] for b in lo_hi] if fit_offsets else []))
    scale = np.array([p.scale for p in params] + ([1.0] * F if fit_offsets else []))
    offset_names = tuple(f"start_offset_s[{Path(tr.path).name}]" for tr in trajs) if fit_offsets else ()

    def residuals(x: np.ndarray, sims=None) -> np.ndarray:
        sims = sims if sims is not None else sim(x[:P])
        taus = x[P:] if fit_offsets else np.zeros(F)
        return np.concatenate([align(tr, s, tau, opts).residuals for tr, s, tau in zip(trajs, sims, taus)])

    def initial_offsets(theta) -> np.ndarray:
        return _best_offsets(trajs, sim(theta), opts, lo_hi)[0] if fit_offsets else np.zeros(0)

    if start is not None:
        starts = [checked_start(start, names, low[:P], high[:P])]
        scan_table = np.zeros((0, P + 1))
    elif scan:
        grids = np.meshgrid(*[np.array(p.scan) for p in params], indexing="ij")
        pts = np.column_stack([g.ravel() for g in grids])
        costs = []
        for pt in pts:
            if fit_offsets:
                costs.append(_best_offsets(trajs, sim(pt), opts, lo_hi)[1])
            else:
                costs.append(0.5 * float(np.sum(residuals(pt) ** 2)))
        costs_a = np.array(costs)
        scan_table = np.column_stack([pts, costs_a])
        # scales: a competing basin is a factor of 2 (|log| > 0.7) away in some parameter
        starts = pick_starts(pts, costs_a, lambda a, b: bool(np.max(np.abs(np.log(a / b))) > 0.7))
        if progress:
            progress(f"scan: {len(pts)} points, best cost {float(np.min(costs_a)):.4g} at "
                     + ", ".join(f"{n}={v:g}" for n, v in zip(names, starts[0])))
    else:
        starts = [np.array([p.default for p in params])]
        scan_table = np.zeros((0, P + 1))

    def jac(x: np.ndarray) -> np.ndarray:
        base_sims = sim(x[:P])
        r0 = residuals(x, base_sims)
        cols = []
        for k in range(P):
            step = FD_STEP * scale[k]
            step = -step if x[k] + step > high[k] else step
            xk = x.copy()
            xk[k] += step
            cols.append((residuals(xk) - r0) / step)
        for f in range(F if fit_offsets else 0):
            step = OFFSET_STEP if x[P + f] + OFFSET_STEP <= high[P + f] else -OFFSET_STEP
            xk = x.copy()
            xk[P + f] += step
            cols.append((residuals(xk, base_sims) - r0) / step)
        return np.column_stack(cols) if cols else np.zeros((len(r0), 0))

    x0s = []
    for th0 in starts:
        th0 = np.clip(th0, low[:P] * (1 + 1e-9), high[:P] * (1 - 1e-9))
        x0s.append(np.clip(np.concatenate([th0, initial_offsets(th0)]), low + 1e-9 * scale, high - 1e-9 * scale))
    best = multistart(residuals, jac, x0s, low, high, scale, max_nfev, progress)
    x = best.x
    J = jac(x)
    r = residuals(x)
    all_names = names + offset_names
    Q = len(all_names)
    ident = identifiability(J, scale, all_names)
    std, corr, identifiable, sv = ident.std, ident.correlation, ident.identifiable, ident.singular_values
    reasons = [ident.reason] if ident.reason else []
    taus = x[P:] if fit_offsets else np.zeros(F)
    sims = sim(x[:P])
    alignments = [align(tr, s, tau, opts) for tr, s, tau in zip(trajs, sims, taus)]
    dof = max(1, len(r) - Q - sum(translations(tr, opts) for tr in trajs))
    return SwimFitResult(names=names, best=x, std=std, correlation=corr, identifiable=identifiable,
                         unidentifiable_reason="; ".join(reasons), residuals=r, cost=float(best.cost),
                         converged=bool(best.success), message=str(best.message), simulations=sim.simulations,
                         scan=scan_table, singular_values=sv, reduced_chi_square=float(np.sum(r**2)) / dof, dof=dof,
                         offset_names=offset_names, alignments=alignments, status=int(best.status),
                         max_evaluations=int(max_nfev), evaluations=int(best.nfev))


def _num(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def at_bounds(res: SwimFitResult) -> list[str]:
    """Physics parameters whose fitted value sits on a bound: the data want a value outside the
    plausible range (often a sign that what is held fixed, e.g. the thrust, is wrong); their std
    is not an interval there."""
    out = []
    for n, v in zip(res.names, res.best):
        p = SWIM_PARAMETERS[n]
        if v <= p.low * (1 + 1e-6) or v >= p.high * (1 - 1e-6):
            out.append(n)
    return out


def swim_fit_summary(res: SwimFitResult, trajectories: Sequence[SwimTrajectory], model_file: str | None,
                     options: SwimFitOptions) -> dict[str, Any]:
    """The ``--json`` object: fitted {name: scale or null}, std, correlation, residuals, cost, ..."""
    P = len(res.names)
    names = res.all_names
    trajs = []
    for k, (tr, al) in enumerate(zip(trajectories, res.alignments)):
        n_res = sum(int(np.isfinite(tr.position[:, a]).sum()) for a in tr.axes)
        d = al.simulated - tr.position
        rms = float(np.sqrt(np.nanmean(np.sum(np.where(np.isfinite(d), d, 0.0) ** 2, axis=1)
                                       [np.isfinite(d[:, list(tr.axes)]).any(axis=1)])))
        trajs.append({
            "path": tr.path, "label": tr.label, "configuration": tr.configuration,
            "controller_s": list(tr.controller), "observed_axes": "".join("xyz"[a] for a in tr.axes),
            "position_samples": n_res, "heading_samples": int(np.isfinite(tr.heading).sum()) if tr.heading is not None
            else 0, "sigma_m": {"xyz"[a]: float(tr.sigma[a]) for a in tr.axes},
            "heading_sigma_rad": _num(tr.heading_sigma),
            "start_offset_s": float(res.best[P + k]) if res.offset_names else None,
            "start_offset_std_s": _num(res.std[P + k]) if res.offset_names else None,
            "camera_rotation_deg": math.degrees(al.rotation) if options.align == "rotation" else None,
            "rms_position_error_m": rms,
        })
    return {
        "fitted": res.fitted(),
        "std": {k: _num(s) for k, s in zip(res.names, res.std[:P])},
        "std_scaled": {k: _num(s) for k, s in zip(res.names, res.std_scaled[:P])},
        "best_point": {k: float(v) for k, v in zip(names, res.best)},
        "identifiable": {k: bool(v) for k, v in zip(names, res.identifiable)},
        "unidentifiable": res.unidentifiable_reason or None,
        "at_bounds": at_bounds(res),
        "correlation_names": list(names),
        "correlation": [[_num(res.correlation[i, j]) for j in range(len(names))] for i in range(len(names))],
        "singular_values": [float(s) for s in res.singular_values],
        "residuals": [float(r) for r in res.residuals],
        "trajectories": trajs,
        "cost": res.cost,
        "reduced_chi_square": res.reduced_chi_square,
        "degrees_of_freedom": res.dof,
        "chi_square_p": res.chi_square_p,
        "warnings": list(res.warnings),
        "converged": res.converged,
        "message": res.message,
        "not_converged": res.not_converged("--max-evaluations") or None,
        "max_evaluations": res.max_evaluations,
        "evaluations": res.evaluations,
        "simulations": res.simulations,
        "parameters": {n: {"body_keys": list(SWIM_PARAMETERS[n].keys), "indices": list(SWIM_PARAMETERS[n].indices),
                           "meaning": "scale on the base body's values"} for n in res.names},
        "model_file": model_file,
    }


def fitted_swim_model(res: SwimFitResult, data_paths: Sequence[str | Path], base_body, base=None, note: str = ""):
    """The Model of ``base`` (or an empty one) with ``[body]`` vectors of ``base_body`` scaled by the
    identifiable fitted scales, each with the data files' SHA-256, the time and the scales' std in
    its note; the feather values of ``base`` are kept; plus a ``[fit]`` summary."""
    import datetime

    from featherstar.model import DataRef, Model, Provenance

    when = datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0).isoformat()
    refs = tuple(DataRef.of(p) for p in data_paths)
    P = len(res.names)
    ok = [(n, float(v), float(s)) for n, v, s, good in zip(res.names, res.best[:P], res.std[:P], res.identifiable[:P])
          if good]
    body = dict(base.body) if base is not None else {}
    fitted_body = body_with(base_body, [n for n, _, _ in ok], [v for _, v, _ in ok])
    for key in ("added_mass", "linear_damping", "quadratic_damping"):
        used = [(n, v, s) for n, v, s in ok if key in SWIM_PARAMETERS[n].keys]
        if not used:
            continue
        scales = "; ".join(f"{n} = {v:.6g} +- {s:.2g} (1 std, 95 % [{v - 1.96 * s:.4g}, {v + 1.96 * s:.4g}]) x "
                           f"components {', '.join(str(i + 1) for i in SWIM_PARAMETERS[n].indices)}"
                           for n, v, s in used)
        text = f"{note}: {scales} of the base body {list(getattr(base_body, key))}"
        body[key] = (tuple(getattr(fitted_body, key)), Provenance("fitted", None, refs, when, text))
    fit = {"command": "calibrate swim", "parameters": list(res.names), "cost": res.cost, "converged": res.converged,
           "residuals": int(len(res.residuals)),
           "scales": {n: v for n, v, _ in ok}, "std": {n: s for n, _, s in ok if math.isfinite(s)},
           "correlation": [[float(x) if math.isfinite(x) else 0.0 for x in row[:P]] for row in
                           np.asarray(res.correlation)[:P]]}
    if res.unidentifiable_reason:
        fit["unidentifiable"] = res.unidentifiable_reason
    return dataclasses.replace(base, body=body, fit=fit, path=None) if base is not None else Model(body=body, fit=fit)
