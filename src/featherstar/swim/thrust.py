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


@dataclasses.dataclass(frozen=True)
class LayerThrust:
    """Thrust table of one feather of a layer.

    Attributes:
        axial: (S,) force along the feather's thrust direction [N], S = 1 for a constant.
        radial: (S,) force along the feather, outwards [N].
        period: stroke period [s].
        mean: the last-cycle mean axial thrust [N].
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


def _servo(speed_scale: float):
    from featherstar.stroke import ServoModel

    base = ServoModel()
    return dataclasses.replace(base, no_load_speed=base.no_load_speed * speed_scale)


@functools.lru_cache(maxsize=256)
def _feather_run(width: float, length: float, stroke, servo: bool, servo_speed_scale: float = 1.0, model=None):
    from featherstar.feather import FeatherParams, SimulationOptions, simulate

    # at least SAMPLES_PER_RAMP samples in the shorter ramp, so the table resolves the pulse
    spc = max(100, math.ceil(SAMPLES_PER_RAMP * stroke.period / min(stroke.rise, stroke.fall)))
    feather = FeatherParams(width=width, length=length)
    opts = SimulationOptions(cycles=FEATHER_CYCLES, servo=_servo(servo_speed_scale) if servo else None,
                             samples_per_cycle=spc)
    if model is not None:  # a model file (featherstar.model.Model): its feather values and drag law
        feather, opts = model.apply_feather(feather), model.apply_options(opts)
    ds = simulate(feather, stroke, opts)
    last = slice(ds.sizes["sample"] - spc, ds.sizes["sample"])
    axial = np.asarray(ds["thrust"].values[last], dtype=float)
    radial = np.asarray(ds["root_force"].values[last, 0], dtype=float)
    log.debug("feather %.0f x %.0f mm %s servo=%s: mean thrust %.4g N", width * 1e3, length * 1e3, stroke, servo,
              float(ds["mean_thrust"]))
    return axial, radial, float(ds["mean_thrust"]), bool(ds["periodic"]), float(ds["remaining_drift"])


def layer_thrust(layer: Layer, mode: str = "mean", source: str = "feather", servo: bool = False,
                 radial: bool = False, servo_speed_scale: float = 1.0, model=None) -> LayerThrust:
    """Thrust table of one feather of ``layer`` (see module docstring); ``model``: a model file
    (featherstar.model.Model) whose feather values and drag law the feather simulator uses, or None."""
    require_choice("thrust mode", mode, THRUST_MODES)
    require_choice("thrust source", source, THRUST_SOURCES)
    period = layer.stroke.period
    if source == "robot":
        return LayerThrust(np.array([layer.thrust]), np.zeros(1), period, layer.thrust)
    axial, radial_force, mean, periodic, drift = _feather_run(layer.feather_width, layer.feather_length, layer.stroke,
                                                              servo, servo_speed_scale, model)
    rad = radial_force if radial else np.zeros_like(radial_force)
    if mode == "mean":
        return LayerThrust(np.array([mean]), np.array([float(rad.mean())]), period, mean, periodic, drift)
    return LayerThrust(axial.copy(), rad.copy(), period, mean, periodic, drift)
