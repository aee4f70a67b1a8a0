"""Known truths for profile fits: a rig file (the layout of ``featherstar rig measure``) of a
feather simulated at a chosen truth, sampled as the rig samples, with its defects.

Independent of the fit's predictor: the truth's last cycle (simulated at 400 samples per cycle)
is read at the exact phase of each load-cell sample of an 80 per second clock that starts at a
random time in each repeat; each sample gets Gaussian noise ``noise_N``, each repeat a tare error
(the mean of ``tare_samples`` noisy samples at rest); the phase stamps are whole milliseconds
(truncated, as the board's ``phase_ms``); bins as ``rig.measure`` makes them.
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from featherstar.feather import FeatherParams, SimulationOptions, simulate
from featherstar.stroke import Stroke

SAMPLE_RATE = 80.0
PHASE_BINS = 40


def rig_file(path, width_mm=40.0, length_mm=120.0, stroke=Stroke(0.1, 0.5, 0.0), modulus_gpa=1.9, *, cycles=4,
             drag_scale=1.0, repeats=3, measured_cycles=6, noise_N=2e-3, tare_samples=64, seed=0,
             ms_stamps=True):
    """Write the rig file; returns the truth's last-cycle mean thrust [N]."""
    rng = np.random.default_rng(seed)
    f = FeatherParams.from_mm(width_mm, length_mm, youngs_modulus=modulus_gpa * 1e9, drag_scale=drag_scale)
    ds = simulate(f, stroke, SimulationOptions(cycles=cycles, samples_per_cycle=400))
    period = float(ds.period.values)
    ph = np.asarray(ds.phase.values)[-400:] % 1.0
    th = np.asarray(ds.thrust.values)[-400:]
    order = np.argsort(ph)
    ph, th = ph[order], th[order]
    n_bins = int(max(4, min(PHASE_BINS, period * SAMPLE_RATE // 2)))
    raw = {k: [] for k in ("force", "phase", "used", "repeat")}
    repeat_thrust, profile = np.empty(repeats), np.full((repeats, n_bins), np.nan)
    for r in range(repeats):
        t = rng.uniform(0, 1 / SAMPLE_RATE) + np.arange(int(measured_cycles * period * SAMPLE_RATE)) / SAMPLE_RATE
        exact = (t % period) / period
        force = np.interp(exact, ph, th, period=1.0) + noise_N * rng.standard_normal(t.size)
        force += noise_N / math.sqrt(tare_samples) * rng.standard_normal()  # the repeat's tare error
        period_ms = int(round(period * 1000))
        stamp = np.floor(exact * period_ms) / period_ms if ms_stamps else exact
        raw["force"].append(force)
        raw["phase"].append(stamp)
        raw["used"].append(np.ones(t.size, bool))
        raw["repeat"].append(np.full(t.size, r + 1))
        repeat_thrust[r] = force.mean()
        bins = np.minimum((stamp * n_bins).astype(int), n_bins - 1)
        for b in range(n_bins):
            if (bins == b).any():
                profile[r, b] = force[bins == b].mean()
    out = xr.Dataset(
        {"repeat_thrust": ("repeat", repeat_thrust), "profile": (("repeat", "phase"), profile),
         **{f"raw_{k}": ("raw", np.concatenate(v)) for k, v in raw.items()}},
        coords={"repeat": np.arange(1, repeats + 1), "phase": (np.arange(n_bins) + 0.5) / n_bins},
        attrs={"width_mm": width_mm, "length_mm": length_mm, "rise_s": stroke.rise, "fall_s": stroke.fall,
               "hold_s": stroke.hold, "amplitude_deg": math.degrees(stroke.amplitude), "shape": stroke.shape,
               "tare_samples": tare_samples, "phase_stamp_s": 1e-3 if ms_stamps else 0.0})
    out.to_netcdf(path, engine="h5netcdf")
    return float(np.mean(th))
