"""Per-layer thrust for the swimming model: stroke-mean or time-resolved, from the feather simulator.

``mean``: the last-cycle mean thrust of one feather of the layer (a table of one sample).
With ``radial=True`` also the mean (or, resolved, the time series) of the radial root force.
That force is off by default: SPEC's robot model applies thrust along each feather's direction
only, and the feather simulator's mean radial force is large (about -2x the thrust for the
120 x 40 mm feather, pulling the root inwards) and cancels only in rings with opposite pairs;
with it on, an asymmetric ring is pushed sideways harder than forwards, which the source's
observations (straight swimming whenever thrust passes through the centre) do not show.
``resolved``: the last cycle's root force, axial (``thrust``: z part less the static net weight)
and radial (``root_force`` x, along the feather at rest = outwards), sampled over one period and
repeated periodically from t = 0 (all layers start their stroke at t = 0).
``robot`` source: the layer's ``thrust_N`` from the robot file, constant (no simulation).

``stream=True`` (the swim's ``stream`` feather model): the same tables at each speed of
STREAM_SPEEDS, from the flexible chain flapping in a stream of that speed against its thrust
(``SimulationOptions.inflow``, one batch per design); the kernel reads each feather's at its own
speed. The chain's drag scale is then the swim's ``feather_drag_scale`` (the chain's drag along
the thrust axis is the feather's whole drag in that direction).
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import math

import numpy as np

from featherstar.errors import require_choice
from featherstar.robot.layout import Layer

log = logging.getLogger(__name__)

THRUST_MODES = ("mean", "resolved")
THRUST_SOURCES = ("feather", "robot")
#: Feather-simulator cycles per layer thrust (the source ran 10).
FEATHER_CYCLES = 10
#: Samples of the resolved table in the shorter of the stroke's two ramps, at least.
SAMPLES_PER_RAMP = 25
#: Stream speeds of the stream model's tables [m/s]: evenly spaced (the kernel's lookup needs it),
#: 10 mm/s apart (linear interpolation then errs by < 0.02 mN on p*'s curve, whose second
#: difference is 0.13 mN per (10 mm/s)^2), from a robot backing at 50 mm/s to twice the source's
#: fastest measured swim; beyond them the kernel extrapolates linearly.
STREAM_SPEEDS = tuple(round(-0.05 + 0.01 * i, 10) for i in range(16))


@dataclasses.dataclass(frozen=True)
class LayerThrust:
    """Thrust table of one feather of a layer.

    Attributes:
        axial: (U, S) force along the feather's thrust direction [N] at each stream speed of
            ``inflow`` over one period, S = 1 for a constant.
        radial: (U, S) force along the feather, outwards [N].
        period: stroke period [s].
        mean: the last-cycle mean axial thrust in still water [N].
        periodic: whether the feather simulation had settled (remaining drift <= 0.5 %).
        remaining_drift: the estimated remaining drift of its cycle means, relative (see
            ``featherstar.feather.periodic``); 0 for the robot file's thrust.
    """

    axial: np.ndarray
    radial: np.ndarray
    period: float
    mean: float
    periodic: bool = True
    remaining_drift: float = 0.0
    inflow: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(1))
    zero_thrust_speed: float = math.nan


def _servo(speed_scale: float):
    from featherstar.stroke import ServoModel

    base = ServoModel()
    return dataclasses.replace(base, no_load_speed=base.no_load_speed * speed_scale)


def feather_inputs(width: float, length: float, stroke, servo: bool, servo_speed_scale: float, model,
                   samples_per_cycle: int | None = None):
    """(FeatherParams, SimulationOptions, samples per cycle) of one feather of a layer as the swim
    simulates it: FEATHER_CYCLES cycles, the servo model (its speed scaled) or an exact root, and
    a model file's feather values and drag law (``model``, or None); samples per cycle: given, or
    enough to resolve the stroke's shorter ramp."""
    from featherstar.feather import FeatherParams, SimulationOptions

    # at least SAMPLES_PER_RAMP samples in the shorter ramp, so the table resolves the pulse
    spc = samples_per_cycle or max(100, math.ceil(SAMPLES_PER_RAMP * stroke.period / min(stroke.rise, stroke.fall)))
    feather = FeatherParams(width=width, length=length)
    opts = SimulationOptions(cycles=FEATHER_CYCLES, servo=_servo(servo_speed_scale) if servo else None,
                             samples_per_cycle=spc)
    if model is not None:  # a model file (featherstar.model.Model): its feather values and drag law
        feather, opts = model.apply_feather(feather), model.apply_options(opts)
    return feather, opts, spc


def on_even_phases(phase: np.ndarray, values: np.ndarray) -> np.ndarray:
    """One period's samples (S,) at stroke phases ``phase`` (S,) [cycles] moved onto the S even
    phases k / S (linear interpolation, periodic: ``np.interp`` with period 1, as
    ``calibrate.predict`` reads a cycle). The kernel samples at step starts, up to a step apart
    from the even instants, and its steps differ in length between the stroke's segments; read as
    evenly spaced, p*'s table (40 x 120 mm) on a 0.1/1.0/1.0 s stroke averaged 2.06 % above the
    exact cycle mean (on 0.1/0.5/0 s: 0.69 % below), interpolated 0.42 % (0.35 %) above
    (tests/swim/test_swim_physics.py)."""
    frac = phase - np.floor(phase)
    return np.interp(np.arange(frac.size) / frac.size, frac, values, period=1.0).astype(float)


@functools.lru_cache(maxsize=64)
def _feather_stream_run(width: float, length: float, stroke, servo: bool, servo_speed_scale: float, model,
                        drag_scale: float):
    """(axial (U, S), radial (U, S), means (U,), periodic, drift, zero-thrust speed) at STREAM_SPEEDS."""
    from featherstar.feather import simulate
    from featherstar.feather.curve import curve_drift, zero_thrust_speed
    from featherstar.feather.simulate import PERIODIC_TOLERANCE

    feather, opts, spc = feather_inputs(width, length, stroke, servo, servo_speed_scale, model)
    feather = dataclasses.replace(feather, drag_scale=drag_scale)
    ds = simulate(feather, stroke, opts, inflows=list(STREAM_SPEEDS))
    phase = ds["phase"].values[:, -spc:]
    axial = np.stack([on_even_phases(f, v) for f, v in zip(phase, ds["thrust"].values[:, -spc:])])
    radial = np.stack([on_even_phases(f, v) for f, v in zip(phase, ds["root_force"].values[:, -spc:, 0])])
    means = np.asarray(ds["mean_thrust"].values, dtype=float)
    drift = float(np.max(curve_drift(ds["remaining_drift"].values, means)))
    zero = zero_thrust_speed(np.array(STREAM_SPEEDS), means)
    log.debug("feather %.0f x %.0f mm %s in a stream: mean thrust %.4g N at rest, 0 at %.4g m/s", width * 1e3,
              length * 1e3, stroke, means[STREAM_SPEEDS.index(0.0)], zero)
    return axial, radial, means, drift <= PERIODIC_TOLERANCE, drift, zero


@functools.lru_cache(maxsize=256)
def _feather_run(width: float, length: float, stroke, servo: bool, servo_speed_scale: float = 1.0, model=None):
    from featherstar.feather import simulate

    feather, opts, spc = feather_inputs(width, length, stroke, servo, servo_speed_scale, model)
    ds = simulate(feather, stroke, opts)
    phase = ds["phase"].values[-spc:]
    axial = on_even_phases(phase, ds["thrust"].values[-spc:])
    radial = on_even_phases(phase, ds["root_force"].values[-spc:, 0])
    log.debug("feather %.0f x %.0f mm %s servo=%s: mean thrust %.4g N", width * 1e3, length * 1e3, stroke, servo,
              float(ds["mean_thrust"]))
    return axial, radial, float(ds["mean_thrust"]), bool(ds["periodic"]), float(ds["remaining_drift"])


def layer_thrust(layer: Layer, mode: str = "mean", source: str = "feather", servo: bool = False,
                 radial: bool = False, servo_speed_scale: float = 1.0, model=None, stream: bool = False,
                 drag_scale: float = 1.0) -> LayerThrust:
    """Thrust table of one feather of ``layer`` (see module docstring); ``model``: a model file
    (featherstar.model.Model) whose feather values and drag law the feather simulator uses, or None;
    ``stream``: tables at STREAM_SPEEDS, the chain's drag scaled by ``drag_scale``."""
    require_choice("thrust mode", mode, THRUST_MODES)
    require_choice("thrust source", source, THRUST_SOURCES)
    period = layer.stroke.period
    if source == "robot":
        if stream:
            raise ValueError("the stream feather model needs the feather simulator's thrust (thrust source "
                             "'feather'), not the robot file's constant thrust_N")
        return LayerThrust(np.array([[layer.thrust]]), np.zeros((1, 1)), period, layer.thrust)
    if stream:
        axial, radial_force, means, periodic, drift, zero = _feather_stream_run(
            layer.feather_width, layer.feather_length, layer.stroke, servo, servo_speed_scale, model, drag_scale)
        inflow = np.array(STREAM_SPEEDS)
        mean = float(means[STREAM_SPEEDS.index(0.0)])
    else:
        a1, r1, mean, periodic, drift = _feather_run(layer.feather_width, layer.feather_length, layer.stroke, servo,
                                                     servo_speed_scale, model)
        axial, radial_force, zero, inflow = a1[None, :], r1[None, :], math.nan, np.zeros(1)
        means = np.array([mean])
    rad = radial_force if radial else np.zeros_like(radial_force)
    if mode == "mean":
        return LayerThrust(means[:, None].copy(), rad.mean(axis=1, keepdims=True), period, mean, periodic, drift,
                           inflow, zero)
    return LayerThrust(axial.copy(), rad.copy(), period, mean, periodic, drift, inflow, zero)
