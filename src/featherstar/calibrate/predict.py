"""The model's prediction of every measurement for many parameter sets, in one simulate batch."""

from __future__ import annotations

import dataclasses
import logging
from typing import Any, Sequence

import numpy as np

from featherstar.calibrate.data import Measurement
from featherstar.calibrate.parameters import FIT_PARAMETERS
from featherstar.errors import SimulationDiverged
from featherstar.feather import FeatherParams, SimulationOptions, simulate

log = logging.getLogger(__name__)


def _designs(measurements: Sequence[Measurement], names: Sequence[str], thetas: np.ndarray, model):
    feathers, strokes = [], []
    for theta in thetas:
        for m in measurements:
            f = FeatherParams.from_mm(m.width_mm, m.length_mm)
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


def _reduce(ds, measurements: Sequence[Measurement], count: int, opts: SimulationOptions) -> np.ndarray:
    """(count, len(measurements)) predicted mean thrust [N] from a batch Dataset."""
    n = len(measurements)
    per = opts.samples_per_cycle
    thrust = np.asarray(ds.thrust.values)[:, -per:]
    phase = np.asarray(ds.phase.values)[:, -per:]
    mean = np.asarray(ds.mean_thrust.values)
    out = np.empty(count * n)
    for d in range(count * n):
        m = measurements[d % n]
        if m.phases is None:
            out[d] = mean[d]
        else:  # the rig's samples: the last cycle at the measured phases, averaged as the rig does
            frac = phase[d] - np.floor(phase[d])
            order = np.argsort(frac)
            out[d] = float(np.interp(m.phases, frac[order], thrust[d][order], period=1.0).mean())
    return out.reshape(count, n)


def predict(measurements: Sequence[Measurement], names: Sequence[str], thetas, model=None,
            options: SimulationOptions | None = None) -> np.ndarray:
    """Predicted thrust [N] (len(thetas), len(measurements)) for parameter sets ``thetas``
    (rows of values of ``names`` in their edge units), on top of ``model`` (a Model or None).

    One simulate batch for all; a set whose simulation diverges gets NaN (the others are rerun).
    """
    thetas = np.atleast_2d(np.asarray(thetas, float))
    opts = options or SimulationOptions()
    if model is not None:
        opts = model.apply_options(opts)
    feathers, strokes = _designs(measurements, names, thetas, model)
    try:
        return _reduce(simulate(feathers, strokes, opts), measurements, len(thetas), opts)
    except SimulationDiverged as exc:
        if len(thetas) == 1:
            log.warning("calibrate: parameters %s diverged (%s)", dict(zip(names, thetas[0])), exc)
            return np.full((1, len(measurements)), np.nan)
        return np.vstack([predict(measurements, names, t[None], model, options) for t in thetas])


def last_cycles(measurements: Sequence[Measurement], names: Sequence[str], theta, model=None,
                options: SimulationOptions | None = None) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per measurement, the model's last cycle at ``theta``: (phase fraction ascending, thrust [N])."""
    opts = options or SimulationOptions()
    if model is not None:
        opts = model.apply_options(opts)
    feathers, strokes = _designs(measurements, names, np.atleast_2d(np.asarray(theta, float)), model)
    ds = simulate(feathers, strokes, opts)
    per = opts.samples_per_cycle
    out = []
    for d in range(len(measurements)):
        ph = np.asarray(ds.phase.values)[d, -per:]
        frac = ph - np.floor(ph)
        order = np.argsort(frac)
        out.append((frac[order], np.asarray(ds.thrust.values)[d, -per:][order]))
    return out
