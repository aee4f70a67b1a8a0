"""Simulate flapping feathers: one design or a batch, results as an xarray Dataset.

``simulate(feather, stroke)`` runs the chain model of ``featherstar.feather.kernel`` from the
static equilibrium at the stroke's start for ``cycles`` periods with fixed steps of RK4 or of the
linearly implicit ROS34PW2 (``SimulationOptions.integrator``, "auto" by default), and returns
root force, thrust, torque and shape over time with per-cycle means. Lists of feathers and
strokes (broadcast against each other) run as one parallel batch with a leading ``design`` axis;
a batched result equals the one-at-a-time result (to round-off where the batch runs in lock-step
lanes, ``LANES``; bit for bit otherwise).

Each design is planned once (``featherstar.feather.plan.plan_design``: integrator, step, whole
steps per segment, cost), and the kernel's inputs and thread lanes read the plan.
"""

from __future__ import annotations

import dataclasses
import logging
from typing import TYPE_CHECKING, Sequence

import numpy as np

from featherstar import constants
from featherstar.errors import (
    SimulationDiverged, require_choice, require_in_range, require_int_at_least, require_positive,
)
from featherstar.feather import layout
from featherstar.feather.choices import DEFAULT_INTEGRATOR, INTEGRATOR_CHOICES, INTEGRATORS
from featherstar.feather.linear import (
    element_added_mass, element_mass, element_net_weight, joint_stiffness, mode_frequency,
)
from featherstar.feather.params import FeatherParams
from featherstar.feather.periodic import DRIFT_TOLERANCE
from featherstar.feather.plan import DesignPlan, plan_design
from featherstar.feather.statics import equilibrium_angles, node_positions
from featherstar.feather.summary import last_cycle_figures
from featherstar.hydro.medium import WATER, Medium
from featherstar.stroke import ServoModel, Stroke, stroke_angle

if TYPE_CHECKING:
    import xarray as xr

    from featherstar.hydro.drag import DragModel

# The compiled kernel (numba), the drag models and xarray are imported where they are used, so
# that importing this module (every command-line parser does) stays light.

log = logging.getLogger(__name__)

#: Changes whenever a change to the model changes results (part of every stored design's key).
# 4: linear ramps' corner impulses; 5: added mass on d(v.n)/dt; 6: auto takes RK4 for linear ramps
# (ROS34PW2 was up to 7.5 % off there), and faster kernels move every number by up to 0.16 %;
# 7: RK4 takes 0.8 of its stability limit, not 0.6 (RK4 designs move by up to 0.03 %); with it
# the swim's resolved thrust tables moved onto even phases (swim.thrust.on_even_phases).
MODEL_VERSION = "feather-chain-7"

_NAMES = {code: name for name, code in INTEGRATORS.items()}
#: Local error tolerance of ROS34PW2's optional step-size control (``featherstar.feather.
#: rosenbrock.error_norm``; times dt_scale^3, so that dt_scale still refines the steps about in
#: proportion); 0 (the default) gives the fixed accuracy steps of ``rosw_step``. Read at each
#: call: set it (e.g. to ADAPTIVE_TOLERANCE) for error-controlled steps. On the paper grid the
#: control needs as many steps as the fixed rule for the same accuracy and costs more per step
#: (rejections, the samples' interpolation), so it is off (docs/feather.md, "Error control").
ROSW_TOLERANCE = 0.0
#: The tolerance that keeps the paper grid within 0.12 % of RK4 at an eighth of its step
#: (0.119 % at worst, 2.34 M steps; the fixed rule: 0.121 %, 2.57 M steps).
ADAPTIVE_TOLERANCE = 2e-5
#: The wet mode whose angular frequency is the rates' absolute scale in the error norm [rad/s]
#: (on the grid mode 2 at 2e-5 beat mode 1 at 1e-4: 0.119 % in 2.34 M steps against 0.133 % in
#: 2.27 M steps and 30 % more CPU time).
ERROR_RATE_MODE = 2
#: Estimated remaining drift of the cycle means (``featherstar.feather.periodic``) above which a
#: run is flagged not yet periodic.
PERIODIC_TOLERANCE = DRIFT_TOLERANCE
#: Lock-step lanes across designs (``featherstar.feather.lanes``) for the fixed-step families:
#: "auto" (default) where at least LANE_MIN_DESIGNS designs of one family and element count can
#: take them, "on" wherever a design can (tests), "off" never: the scalar kernels alone. Read at
#: each call. The lanes equal the scalar kernels to round-off (1e-13 relative on the paper grid,
#: tests/feather/test_lanes.py), not bit for bit: a batch of LANE_MIN_DESIGNS or more equals its
#: designs run one at a time to round-off (a smaller batch, or "off": bit for bit). On the paper
#: grid "auto" is 3.0x faster than "off" (benchmarks/bench_lanes.py).
LANES = "auto"
LANE_MIN_DESIGNS = 8
MAX_INFLOW = constants.MAX_INFLOW_M_S


@dataclasses.dataclass(frozen=True)
class SimulationOptions:
    """How a batch is simulated (shared by every design of the batch).

    Attributes:
        medium: the fluid (water by default).
        drag: drag-coefficient model (FlatPlateDrag by default).
        cycles: stroke periods to simulate, >= 1 (10 in the source).
        servo: servo model between command and root, or None for an exact root (default).
        added_mass: strip-theory added mass on (default) or off.
        samples_per_cycle: output samples per period, >= 4.
        dt_scale: factor (0, 1] on the automatic time step (for convergence studies).
        gravity: [m/s^2].
        integrator: "rosw" (the linearly implicit Rosenbrock-W method ROS34PW2, step set by
            accuracy; ``featherstar.feather.rosenbrock``), "rk4" (classical RK4, step set by
            the stability of the chain's highest mode), or "auto" (default: per design, the
            cheaper of the two at its own step, ``plan.design_integrator``).
        inflow: speed U [m/s] of a uniform stream along the thrust axis, flowing against the
            thrust as the robot's forward motion makes it (negative: the robot moving backwards);
            0 (default): still water. Drag and added mass see the velocity relative to the water.
    """

    medium: Medium = WATER
    drag: DragModel | None = None
    cycles: int = 10
    servo: ServoModel | None = None
    added_mass: bool = True
    samples_per_cycle: int = 100
    dt_scale: float = 1.0
    gravity: float = constants.GRAVITY
    integrator: str = DEFAULT_INTEGRATOR
    inflow: float = 0.0

    def __post_init__(self) -> None:
        require_choice("integrator", self.integrator, INTEGRATOR_CHOICES)
        require_in_range("inflow speed", self.inflow, -MAX_INFLOW, MAX_INFLOW, "m/s")
        require_int_at_least("cycles", self.cycles, 1)
        require_int_at_least("samples per cycle", self.samples_per_cycle, 4)
        require_positive("time-step scale", self.dt_scale)
        if self.dt_scale > 1.0:
            raise ValueError(f"time-step scale must be in (0, 1], got {self.dt_scale!r}")


def kernel_inputs(feather: FeatherParams, stroke: Stroke, opts: SimulationOptions,
                  plan: DesignPlan | None = None) -> tuple[np.ndarray, np.ndarray]:
    """One design's kernel row (N_PARAMS,) (``featherstar.feather.layout``) and its drag table
    (2, TABLE_POINTS) (zeros unless the drag model is a table); ``plan``: the design's plan
    (``plan.plan_design``), made here when not given."""
    from featherstar.hydro.drag import default_drag
    from featherstar.hydro.drag_kernel import KIND_TABLE, TABLE_POINTS

    medium = opts.medium
    drag_model = opts.drag or default_drag()
    drag = drag_model.kernel_form(feather.width, feather.length)
    n_rise, n_hold, n_fall = (plan or plan_design(feather, stroke, opts)).segment_steps
    servo = opts.servo
    p = layout.pack(
        element_length=feather.element_length,
        element_mass=element_mass(feather),
        element_added_mass=element_added_mass(feather, medium, opts.added_mass),
        element_net_weight=element_net_weight(feather, medium, opts.gravity),
        joint_stiffness=joint_stiffness(feather)[0],
        damping_time=feather.damping_time,
        fluid_density=medium.density,
        width=feather.width,
        kinematic_viscosity=medium.kinematic_viscosity if medium.kinematic_viscosity > 0 else 1.0,
        drag_kind=drag.kind, cn0=drag.cn0 * feather.drag_scale, cn1=drag.cn1 * feather.drag_scale,
        ct0=drag.ct0 * feather.drag_scale, ct1=drag.ct1 * feather.drag_scale,
        rise=stroke.rise, fall=stroke.fall, hold=stroke.hold, amplitude=stroke.amplitude, shape=stroke.shape_code,
        servo=layout.SERVO_OFF if servo is None else layout.SERVO_ON,
        servo_no_load_speed=0.0 if servo is None else servo.no_load_speed,
        servo_stall_torque=0.0 if servo is None else servo.stall_torque,
        servo_bandwidth=0.0 if servo is None else servo.bandwidth,
        rise_steps=n_rise, hold_steps=n_hold, fall_steps=n_fall,
        cycles=opts.cycles,
        tolerance=ROSW_TOLERANCE * opts.dt_scale**3,
        error_rate_scale=mode_frequency(feather, medium, ERROR_RATE_MODE, opts.added_mass),
        **{**layout.FRAME_FIELDS, "inflow": opts.inflow},
    )
    if drag.kind == KIND_TABLE:
        if drag.table is None:
            raise ValueError(f"drag model {type(drag_model).__name__}: its kernel form is a table but has no table")
        table = drag.table * feather.drag_scale
    else:
        table = np.zeros((2, TABLE_POINTS))
    return p, table


def _broadcast(feathers, strokes) -> tuple[list[FeatherParams], list[Stroke], bool]:
    single = isinstance(feathers, FeatherParams) and isinstance(strokes, Stroke)
    fl = [feathers] if isinstance(feathers, FeatherParams) else list(feathers)
    sl = [strokes] if isinstance(strokes, Stroke) else list(strokes)
    if not fl or not sl:
        raise ValueError("simulate needs at least one feather and one stroke, got an empty list")
    if len(fl) == 1 and len(sl) > 1:
        fl = fl * len(sl)
    if len(sl) == 1 and len(fl) > 1:
        sl = sl * len(fl)
    if len(fl) != len(sl):
        raise ValueError(f"feathers and strokes must have equal lengths (or one each), got {len(fl)} and {len(sl)}")
    for f in fl:
        if not isinstance(f, FeatherParams):
            raise TypeError(f"expected FeatherParams, got {type(f).__name__}")
    for s in sl:
        if not isinstance(s, Stroke):
            raise TypeError(f"expected Stroke, got {type(s).__name__}")
    return fl, sl, single


def run_kernel(feathers: Sequence[FeatherParams], strokes: Sequence[Stroke], opts: SimulationOptions,
               inflows: Sequence[float] | None = None) -> dict:
    """Run designs of equal element count through the kernel; return the raw arrays.
    ``inflows``: each design's stream speed [m/s] (default: every design at ``opts.inflow``)."""
    import numba

    from featherstar.feather import kernel
    from featherstar.integrate.compile_notice import announce_compile

    n = feathers[0].elements
    rows, tables, y0, methods = [], [], [], []
    servo = opts.servo is not None
    plans = [plan_design(f, s, opts) for f, s in zip(feathers, strokes)]
    speeds = [opts.inflow] * len(feathers) if inflows is None else list(inflows)
    rest: dict[FeatherParams, np.ndarray] = {}  # each feather's start shape, solved once (a grid repeats them)
    for f, s, plan, u in zip(feathers, strokes, plans, speeds):
        p, table = kernel_inputs(f, s, opts if u == opts.inflow else dataclasses.replace(opts, inflow=u), plan)
        methods.append(INTEGRATORS[plan.integrator])
        rows.append(p)
        tables.append(table)
        if f not in rest:
            rest[f] = equilibrium_angles(f, opts.medium, 0.0, opts.gravity)
        state = np.zeros(layout.state_size(n, servo))
        state[:n] = rest[f]
        y0.append(state)
    params = np.ascontiguousarray(rows)
    table_array = np.ascontiguousarray(tables)
    count = len(rows)
    total_samples = opts.cycles * opts.samples_per_cycle
    samples = np.zeros((count, total_samples, layout.N_OUT))
    cycle_thrust = np.zeros((count, opts.cycles))
    cycle_power = np.zeros((count, opts.cycles))
    shapes = np.zeros((count, opts.samples_per_cycle, n))
    status = np.zeros(count, dtype=np.int64)
    stats = np.zeros((count, kernel.N_STATS))
    methods_array = np.asarray(methods, dtype=np.int64)
    costs = np.array([plan.cost for plan in plans])
    y0_array = np.ascontiguousarray(y0)
    family = kernel.families(methods_array, params[:, layout.P_TOL], kernel.has_corners(params))
    # One kernel per integrator family, compiled on its first use only; a single design runs
    # serially (no parallel loop to compile for `feather thrust`). A lone design goes through the
    # serial batch kernel, not through its per-design function called from Python (1 s less to
    # compile): called so, it differed from the same design in a batch by 1e-14 in some process and
    # cache states (a test order) and not in others; through the batch kernel it equals a batch's
    # result bit for bit whatever was compiled before.
    for fam in np.unique(family):
        members = np.nonzero(family == fam)[0]
        members = _run_lanes(int(fam), members, params, n, y0_array, samples, cycle_thrust, cycle_power, shapes,
                             status, stats, costs)
        if members.size == 0:
            continue
        order, lanes = kernel.balanced_lanes(costs[members], numba.get_num_threads())
        batch = kernel.BATCH_KERNELS[int(fam), bool(members.size > 1)]
        with announce_compile(batch, f"the feather kernel ({kernel.FAMILY_NAMES[int(fam)]})"):
            batch(params, table_array, n, y0_array, samples, cycle_thrust, cycle_power, shapes, status, stats,
                  members[order], lanes)
    return dict(params=params, dts=stats[:, kernel.ST_MAX_STEP], steps=stats[:, kernel.ST_STEPS].astype(np.int64),
                rejected=stats[:, kernel.ST_REJECTED].astype(np.int64), samples=samples,
                cycle_thrust=cycle_thrust, cycle_power=cycle_power, shapes=shapes, status=status,
                methods=methods_array)


def _run_lanes(fam: int, members: np.ndarray, params: np.ndarray, n: int, y0: np.ndarray, samples: np.ndarray,
               cycle_thrust: np.ndarray, cycle_power: np.ndarray, shapes: np.ndarray, status: np.ndarray,
               stats: np.ndarray, costs: np.ndarray) -> np.ndarray:
    """Run the designs of ``members`` (one family) that the lanes take (``LANES``) in lock-step
    lanes; return the members left for the scalar kernels."""
    import math

    import numba

    from featherstar.feather import kernel
    from featherstar.integrate.compile_notice import announce_compile

    require_choice("LANES", LANES, ("auto", "on", "off"))
    methods = {kernel.FAMILY_RK4: 0, kernel.FAMILY_ROSW: 1}
    if LANES == "off" or fam not in methods:
        return members
    from featherstar.feather import lanes
    from featherstar.feather.lanes_rhs import lane_eligible

    ok = np.array([lane_eligible(params[m]) for m in members], dtype=bool)
    taken = members[ok]
    if taken.size == 0 or (LANES == "auto" and taken.size < LANE_MIN_DESIGNS):
        return members
    groups = max(1, min(numba.get_num_threads(), math.ceil(taken.size / 8)))
    width = lanes.group_width(taken.size, groups)
    order, bounds = lanes.lane_groups(costs[taken], groups)
    batch = lanes.lanes_batch_parallel if groups > 1 else lanes.lanes_batch
    with announce_compile(batch, f"the feather lanes ({kernel.FAMILY_NAMES[fam]})"):
        batch(methods[fam], params, n, y0, samples, cycle_thrust, cycle_power, shapes, status, stats, taken[order],
              bounds, width)
    return members[~ok]


def simulate(feathers: FeatherParams | Sequence[FeatherParams], strokes: Stroke | Sequence[Stroke],
             options: SimulationOptions | None = None, *, inflows: Sequence[float] | None = None,
             **kwargs) -> xr.Dataset:
    """Simulate one design, or a batch, and return an xarray Dataset.

    Args:
        feathers: a FeatherParams or a sequence of them.
        strokes: a Stroke or a sequence (broadcast against ``feathers``).
        options: SimulationOptions; keyword arguments override its fields
            (e.g. ``cycles=10, medium=AIR, servo=ServoModel()``, ``inflow=0.01``).
        inflows: per-design stream speeds [m/s], broadcast against the designs like ``strokes``
            (a thrust-speed curve is one design at many speeds); default: ``options.inflow``.

    Returns:
        Dataset; for a batch every variable has a leading ``design`` axis. Variables:
        root_force (sample, axis) [N] force of the feather on its root (x along the feather at
        rest, z up); thrust (sample) [N] its z part less the static net weight (what a load cell
        tared at rest reads); root_torque (sample) [N m] actuator torque on the feather;
        root_angle, commanded_angle (sample) [rad]; cycle_mean_thrust (cycle) [N];
        mean_thrust [N] (last cycle); remaining_drift (estimated relative distance of the last
        cycle mean from the periodic limit, ``featherstar.feather.periodic``); periodic (bool:
        remaining drift <= PERIODIC_TOLERANCE, 0.5 %);
        peak_force [N] (largest |dynamic root force| in the last cycle); peak_thrust [N];
        mean_servo_power [W] (mean torque x rate over the last cycle: the actuator's power);
        efficiency (T U / P, the stream's propulsive efficiency over the last cycle; NaN at U = 0);
        shape (frame, node, axis) [m]
        node positions over the last cycle. Coordinates: time (sample) [s], phase (sample)
        [cycles], frame_time (frame) [s], inflow (design) [m/s], cycle_phase (sample) [cycles] the nominal phase
        sample / samples_per_cycle, common to all designs. One design's ``time`` is indexed
        (``ds.sel(time=t, method="nearest")``); a batch's ``cycle_phase`` is
        (``ds.sel(cycle_phase=2.5, method="nearest")``: the same point of the stroke in every design).

    Raises:
        SimulationDiverged: a design's state blew up (names the design).
    """
    opts = dataclasses.replace(options or SimulationOptions(), **kwargs)
    fl, sl, speeds, single, raw = _run_designs(feathers, strokes, opts, inflows)
    ds = _to_dataset(fl, sl, opts, raw, speeds, single)
    # A 1-D index for selecting by time: one design's time itself; a batch's nominal cycle_phase
    # (each design has its own time axis). Indexes are not stored in netCDF (docs/feather.md).
    return ds.set_xindex("time") if single else ds.set_xindex("cycle_phase")


def _run_designs(feathers, strokes, opts: SimulationOptions, inflows: Sequence[float] | None):
    """(feathers, strokes, inflows, single, raw) of a batch: its designs broadcast (one design at
    several speeds repeated), run through the kernel one element count at a time, and each design's
    raw arrays (``run_kernel``'s, one design's slice) in the order given.

    Raises:
        SimulationDiverged: a design's state blew up (names the design).
    """
    from featherstar.feather.kernel import DIVERGED_RATE

    fl, sl, single = _broadcast(feathers, strokes)
    speeds = _inflows(inflows, len(fl), opts)
    if len(speeds) > len(fl):  # one design at several speeds
        fl, sl, single = fl * len(speeds), sl * len(speeds), False
    groups: dict[int, list[int]] = {}
    for i, f in enumerate(fl):
        groups.setdefault(f.elements, []).append(i)
    raw: dict[int, dict] = {}  # design index -> its raw arrays; the groups cover every index
    for n, idx in groups.items():
        res = run_kernel([fl[i] for i in idx], [sl[i] for i in idx], opts, [speeds[i] for i in idx])
        bad = np.flatnonzero(res["status"])
        if bad.size:
            i = idx[int(bad[0])]
            raise SimulationDiverged(
                f"design {i} ({fl[i]}, {sl[i]}) diverged: the state became non-finite or exceeded "
                f"{DIVERGED_RATE} rad/s; try a smaller dt_scale or check the parameters"
            )
        for j, i in enumerate(idx):
            raw[i] = {key: val[j] for key, val in res.items()}
    return fl, sl, speeds, single, [raw[i] for i in range(len(fl))]


def simulate_figures(feathers: Sequence[FeatherParams], strokes: Sequence[Stroke],
                     options: SimulationOptions | None = None) -> dict[str, np.ndarray]:
    """The per-design figures of a batch (``featherstar.feather.summary.last_cycle_figures``, each
    (designs,)) and cycle_mean_thrust (designs, cycles) [N], without building ``simulate``'s Dataset
    of every sample: for callers that keep only these (a sweep's store rows). Equal to the same
    variables of ``simulate(feathers, strokes, options)``.

    Raises:
        SimulationDiverged: as ``simulate``.
    """
    opts = options or SimulationOptions()
    fl, _, _, _, raw = _run_designs(list(feathers), list(strokes), opts, None)
    cycle_thrust = np.stack([r["cycle_thrust"] for r in raw])
    figures = _figures(fl, opts, np.stack([r["samples"] for r in raw]), cycle_thrust,
                       np.stack([r["cycle_power"] for r in raw]))
    figures["cycle_mean_thrust"] = cycle_thrust
    return figures


def _figures(fl: list[FeatherParams], opts: SimulationOptions, samples: np.ndarray, cycle_thrust: np.ndarray,
             cycle_power: np.ndarray) -> dict[str, np.ndarray]:
    """``last_cycle_figures`` of a batch's stacked raw arrays (each feather's static force from its net weight)."""
    static_fz = np.array([-f.elements * element_net_weight(f, opts.medium, opts.gravity) for f in fl])
    return last_cycle_figures(samples, cycle_thrust, cycle_power, static_fz, opts.samples_per_cycle)


def _inflows(inflows: Sequence[float] | None, count: int, opts: SimulationOptions) -> list[float]:
    """Each design's stream speed [m/s]: ``inflows`` broadcast against ``count`` designs, each
    checked as SimulationOptions checks its own."""
    if inflows is None:
        return [opts.inflow] * count
    speeds = [dataclasses.replace(opts, inflow=u).inflow for u in inflows]
    if not speeds:
        raise ValueError("inflows must hold at least one speed, got an empty list")
    if len(speeds) == 1:
        return speeds * count
    if count not in (1, len(speeds)):
        raise ValueError(f"inflows must have one speed per design ({count}) or one design, got {len(speeds)}")
    return speeds


def _to_dataset(fl: list[FeatherParams], sl: list[Stroke], opts: SimulationOptions, raw: list[dict],
                inflows: list[float], single: bool = False) -> xr.Dataset:
    """The batch's Dataset (``simulate``'s variables, a leading ``design`` axis); with ``single``
    (one design) that of design 0 alone, equal to ``isel(design=0)`` of the batch's (``design``
    and the per-design coordinates scalars) without building the batch's first."""
    from featherstar.hydro.drag import default_drag
    from featherstar.labelled import consistent_dataset

    count = len(fl)
    s_per = opts.samples_per_cycle
    total = opts.cycles * s_per
    nmax = max(f.elements for f in fl)
    samples = np.stack([r["samples"] for r in raw])
    periods = np.array([s.period for s in sl])
    time = samples[:, :, layout.OUT_TIME]
    phase = time / periods[:, None]
    shape = np.full((count, s_per, nmax + 2, 2), np.nan)
    # Without a servo the root follows the stroke: the kernel's root angle is the commanded one
    # (the same compiled profile at the same instants), so the stroke is not evaluated again
    # (a first run compiles no array form of the profile: about 0.7 s).
    commanded = samples[:, :, layout.OUT_ANGLE].copy() if opts.servo is None else np.empty((count, total))
    for d, (f, s, r) in enumerate(zip(fl, sl, raw)):
        root = r["samples"][total - s_per:, layout.OUT_ANGLE]
        shape[d, :, : f.elements + 2] = node_positions(r["shapes"], f.element_length, root)
        if opts.servo is not None:
            commanded[d] = stroke_angle(s, time[d])
    cycle_thrust = np.stack([r["cycle_thrust"] for r in raw])
    cycle_power = np.stack([r["cycle_power"] for r in raw])
    last = slice(total - s_per, total)
    figures = _figures(fl, opts, samples, cycle_thrust, cycle_power)
    mean_thrust = figures["mean_thrust"]
    speed = np.asarray(inflows, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        efficiency = np.where(speed != 0.0, mean_thrust * speed / cycle_power[:, -1], np.nan)
    design = np.arange(count)
    data_vars = dict(
        root_force=(("design", "sample", "axis"), samples[:, :, [layout.OUT_FX, layout.OUT_FZ]],
                    {"units": "N", "long_name": "force of the feather on its root"}),
        thrust=(("design", "sample"), samples[:, :, layout.OUT_THRUST],
                {"units": "N", "long_name": "upward root force less the static net weight"}),
        root_torque=(("design", "sample"), samples[:, :, layout.OUT_TORQUE],
                     {"units": "N m", "long_name": "actuator torque on the feather"}),
        root_angle=(("design", "sample"), samples[:, :, layout.OUT_ANGLE],
                    {"units": "rad", "long_name": "root angle of the feather"}),
        commanded_angle=(("design", "sample"), commanded,
                         {"units": "rad", "long_name": "root angle commanded by the stroke"}),
        cycle_mean_thrust=(("design", "cycle"), cycle_thrust,
                           {"units": "N", "long_name": "mean thrust of each cycle"}),
        cycle_mean_servo_power=(("design", "cycle"), cycle_power,
                                {"units": "W", "long_name": "mean servo power of each cycle"}),
        mean_thrust=(("design",), mean_thrust, {"units": "N", "long_name": "mean thrust of the last cycle"}),
        remaining_drift=(("design",), figures["remaining_drift"],
                         {"units": "1", "long_name": "estimated remaining drift of the cycle-mean thrust "
                                                     "(relative)"}),
        periodic=(("design",), figures["periodic"],
                  {"units": "1", "long_name": f"remaining drift <= {PERIODIC_TOLERANCE:g}"}),
        peak_force=(("design",), figures["peak_force"],
                    {"units": "N", "long_name": "largest dynamic root force, last cycle"}),
        peak_thrust=(("design",), figures["peak_thrust"],
                     {"units": "N", "long_name": "largest thrust, last cycle"}),
        mean_servo_power=(("design",), figures["mean_servo_power"],
                          {"units": "W", "long_name": "mean servo power, last cycle"}),
        efficiency=(("design",), efficiency,
                    {"units": "1", "long_name": "propulsive efficiency T U / P, last cycle (NaN at U = 0)"}),
        shape=(("design", "frame", "node", "axis"), shape,
               {"units": "m", "long_name": "node positions, last cycle"}),
        time_step=(("design",), np.array([r["dts"] for r in raw]),
                   {"units": "s", "long_name": "largest time step"}),
        steps=(("design",), np.array([r["steps"] for r in raw]),
               {"units": "1", "long_name": "time steps taken (accepted)"}),
        rejected_steps=(("design",), np.array([r["rejected"] for r in raw]),
                        {"units": "1", "long_name": "time steps rejected by the error control"}),
        integrator=(("design",), np.array([_NAMES[int(r["methods"])] for r in raw]),
                    {"units": "1", "long_name": "time stepping: rk4 or rosw (ROS34PW2)"}),
    )
    coords = dict(
        design=("design", design, {"units": "1", "long_name": "design index, 0-based, in the order given"}),
        sample=("sample", np.arange(total), {"units": "1", "long_name": "output sample index"}),
        cycle_phase=("sample", np.arange(total) / s_per,
                     {"units": "1", "long_name": "nominal stroke phase of the sample (sample / samples per "
                                                 "cycle), common to every design; each design's own phase "
                                                 "differs from it by less than one time step"}),
        phase=(("design", "sample"), phase,
               {"units": "1", "long_name": "stroke phase: time / period (cycles since the start)"}),
        time=(("design", "sample"), time, {"units": "s", "long_name": "time since the stroke started"}),
        frame_time=(("design", "frame"), time[:, last], {"units": "s", "long_name": "time of each shape frame"}),
        cycle=("cycle", np.arange(1, opts.cycles + 1), {"units": "1", "long_name": "stroke cycle, 1-based"}),
        axis=("axis", ["x", "z"], {"units": "1", "long_name": "axis: x along the feather at rest, z up"}),
        width=(("design",), [f.width for f in fl], {"units": "m", "long_name": "feather width"}),
        length=(("design",), [f.length for f in fl], {"units": "m", "long_name": "feather length"}),
        thickness=(("design",), [f.thickness for f in fl], {"units": "m", "long_name": "sheet thickness"}),
        youngs_modulus=(("design",), [f.youngs_modulus for f in fl],
                        {"units": "Pa", "long_name": "Young's modulus of the sheet"}),
        elements=(("design",), [f.elements for f in fl],
                  {"units": "1", "long_name": "rigid elements of the chain"}),
        rise=(("design",), [s.rise for s in sl], {"units": "s", "long_name": "stroke rise time"}),
        fall=(("design",), [s.fall for s in sl], {"units": "s", "long_name": "stroke fall time"}),
        hold=(("design",), [s.hold for s in sl], {"units": "s", "long_name": "stroke hold time"}),
        amplitude=(("design",), [s.amplitude for s in sl], {"units": "rad", "long_name": "stroke amplitude"}),
        period=(("design",), periods, {"units": "s", "long_name": "stroke period"}),
        inflow=(("design",), speed, {"units": "m s-1", "long_name": "speed of the stream against the thrust "
                                                                 "(the swimming speed it stands for)"}),
    )
    if single:
        # isel(design=0) by hand: it took 0.8 ms of a p* run's 11 (tests/feather/test_simulate.py).
        data_vars = {name: _first_design(*spec) for name, spec in data_vars.items()}
        coords = {name: _first_design(*spec) for name, spec in coords.items()}
    # Built directly, not merged by xarray's constructor (the same Dataset): 0.9 ms of p*'s 10.7.
    return consistent_dataset(data_vars, coords, attrs=dict(
        model_version=MODEL_VERSION,
        medium=opts.medium.name,
        fluid_density=opts.medium.density,
        drag_model=type(opts.drag or default_drag()).__name__,
        added_mass=int(opts.added_mass),
        servo=int(opts.servo is not None),
        cycles=opts.cycles,
    ))


def _first_design(dims: str | Sequence[str], data, attrs: dict) -> tuple:
    """A variable's (dims, data, attrs) at design 0: without the design axis where it leads."""
    dims = (dims,) if isinstance(dims, str) else tuple(dims)
    if dims[:1] != ("design",):
        return dims, data, attrs
    return dims[1:], np.asarray(data)[0], attrs
