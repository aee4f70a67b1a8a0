"""The thrust the twin's load cell feels: the feather simulator run for the board's stroke."""

from __future__ import annotations

import logging
import math

import numpy as np

from featherstar.design.presets import P_STAR
from featherstar.device.twin.settings import BoardStroke

log = logging.getLogger(__name__)


class FeatherThrust:
    """Thrust [N] of the running stroke at time ``t`` [s] into it, from the feather simulator.

    One cached run of ``cycles`` cycles per stroke; the last cycle is replayed periodically.
    The feather is ``width`` x ``length`` [m] (default p*).
    """

    def __init__(self, width: float = P_STAR.width, length: float = P_STAR.length, cycles: int = 10,
                 model=None):
        # model: a featherstar.model.Model (the twin's hidden truth, e.g. for calibration tests) or None
        self.width, self.length, self.cycles, self.model = width, length, cycles, model
        self._cache: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}

    def prepare(self, s: BoardStroke) -> None:
        """Simulate the feather for stroke ``s`` now (if not done yet), so that ``__call__`` is cheap."""
        key = (s.rise_ms, s.fall_ms, s.hold_ms, s.amplitude_cdeg, s.shape)
        if key not in self._cache:
            self._cache[key] = self._last_cycle(s)

    def __call__(self, s: BoardStroke, t: float) -> float:
        self.prepare(s)
        frac, thrust = self._cache[(s.rise_ms, s.fall_ms, s.hold_ms, s.amplitude_cdeg, s.shape)]
        period = s.period_ms / 1000
        x = (t / period) % 1.0
        return float(np.interp(x, frac, thrust, period=1.0))

    def _last_cycle(self, s: BoardStroke) -> tuple[np.ndarray, np.ndarray]:
        """(phase fraction 0..1 ascending, thrust [N]) over the simulation's last cycle."""
        from featherstar.feather import FeatherParams, SimulationOptions, simulate
        from featherstar.stroke import Stroke

        stroke = Stroke(s.rise_ms / 1000, s.fall_ms / 1000, s.hold_ms / 1000,
                        math.radians(s.amplitude_cdeg / 100), "cosine" if s.shape == 0 else "linear")
        log.info("twin: simulating the feather for stroke %s", stroke)
        try:
            feather = FeatherParams(width=self.width, length=self.length)
            opts = SimulationOptions(cycles=self.cycles)
            if self.model is not None:
                feather, opts = self.model.apply_feather(feather), self.model.apply_options(opts)
            ds = simulate(feather, stroke, opts)
            phase = np.asarray(ds["phase"].values, dtype=float)
            last = phase >= phase.max() - 1.0
            frac = phase[last] - np.floor(phase[last])
            order = np.argsort(frac)
            return frac[order], np.asarray(ds["thrust"].values, dtype=float)[last][order]
        except (ArithmeticError, ValueError) as exc:  # a diverged simulation: the cell reads 0
            log.warning("twin: feather simulation failed (%s); the load cell reads no thrust", exc)
            return np.array([0.0, 1.0]), np.zeros(2)
