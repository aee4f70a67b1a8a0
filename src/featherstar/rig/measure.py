"""Thrust measurement on the rig: repeats of a stroke, mean thrust per cycle and per repeat.

Each repeat: stop (servo neutral), tare the load cell at rest, start the stroke with the sample
stream on, keep the link alive for ``settle_cycles + cycles`` periods, stop. The board stamps
every sample with its stroke cycle and phase, so cycles are cut on the board's own clock.
"""

from __future__ import annotations

import logging
import math
import warnings
from typing import Callable

import numpy as np
import xarray as xr

from featherstar.device import Device, DeviceError
from featherstar.device.protocol import Event
from featherstar.errors import require_int_at_least, require_positive
from featherstar.device.hx711 import DEFAULT_COUNTS_PER_NEWTON
from featherstar.stroke import Stroke

log = logging.getLogger(__name__)

#: Most phase bins of the mean thrust profile over one stroke (fewer for short strokes, so that
#: each bin gets about two samples per cycle at 80 samples/s).
PHASE_BINS = 40
SAMPLE_RATE = 80.0


def measure(device: Device, stroke: Stroke, cycles: int, repeats: int = 5, *,
            counts_per_newton: float = DEFAULT_COUNTS_PER_NEWTON, settle_cycles: int = 1,
            tare_samples: int = 16, rest: float = 0.3, layer: int = 1,
            progress: Callable[[int, int], None] | None = None,
            geometry_mm: tuple[float, float] | None = None) -> xr.Dataset:
    """Measure the thrust of ``stroke`` on an open rig ``device``.

    Args:
        cycles: stroke periods measured per repeat (after ``settle_cycles`` discarded ones).
        repeats: runs, each tared at rest first.
        counts_per_newton: load-cell calibration [counts/N].
        rest: seconds at neutral before each tare.
        progress: called as ``progress(done, repeats)`` after each repeat.

    Returns:
        Dataset: ``cycle_thrust`` (repeat, cycle) [N] mean thrust of each cycle; ``repeat_thrust``
        (repeat) [N] mean over a repeat's cycles; ``repeat_spread`` (repeat) [N] standard deviation
        over its cycles; ``mean_thrust`` [N] over all cycles; ``spread`` [N] standard deviation of
        the repeat means (ddof 1; 0 for one repeat); ``profile`` (repeat, phase) [N] mean thrust
        per phase bin; ``samples`` (repeat) number of samples used; ``tare_counts`` (repeat) the
        load-cell zero [counts]; the raw samples of every repeat (dimension ``raw``, in order):
        ``raw_repeat``, ``raw_time`` [s] board time, ``raw_counts`` (net of the tare), ``raw_force``
        [N], ``raw_cycle`` (the board's stroke cycle, 0-based), ``raw_phase`` [fraction of the
        period] and ``raw_used`` (inside the measured cycles), so that a fit can use the thrust
        profile over the stroke. Coordinates: repeat, cycle, phase [fraction of the period].
        ``geometry_mm`` (width, length) of the feather, when given, is kept as attributes
        ``width_mm``, ``length_mm`` (``featherstar calibrate`` needs them).

    Raises:
        DeviceError: the board is not a rig build, or it stopped sending samples.
    """
    cycles = require_int_at_least("cycles", cycles, 1)
    repeats = require_int_at_least("repeats", repeats, 1)
    settle_cycles = require_int_at_least("settle cycles", settle_cycles, 0)
    require_positive("counts per newton", counts_per_newton, "counts/N")
    if device.info is not None and not device.info.rig:
        raise DeviceError(f"{device.url} runs the robot firmware; the rig needs the rig build (HX711)")
    period = stroke.period
    period_ms = int(round(period * 1000))
    total = settle_cycles + cycles
    n_bins = int(max(4, min(PHASE_BINS, period * SAMPLE_RATE // 2)))
    cycle_thrust = np.full((repeats, cycles), np.nan)
    profile = np.full((repeats, n_bins), np.nan)
    used = np.zeros(repeats, dtype=int)
    tares = np.zeros(repeats, dtype=int)
    raw: dict[str, list] = {k: [] for k in ("repeat", "time", "counts", "force", "cycle", "phase", "used")}
    device.set_stroke(layer, stroke)
    for r in range(repeats):
        device.stop()
        device.keepalive(rest)
        tare = tares[r] = device.tare(tare_samples)
        device.take_samples()
        device.telemetry(True)
        events_before = len(device.events)
        device.start([layer])
        # Run until the board reports the last wanted cycle finished (its clock, not ours); the
        # deadline is on the session's clock (the board's own for sim://?clock=virtual).
        deadline = device.now() + total * period * 3 + 5.0
        samples = []
        while True:
            device.keepalive(min(0.25, period))
            samples += device.take_samples()
            if samples and samples[-1].running and samples[-1].cycle >= total:
                break
            if any(code == Event.WATCHDOG for _, code, _ in device.events[events_before:]):
                raise DeviceError(f"the board's watchdog stopped the stroke in repeat {r + 1} (board event WATCHDOG: "
                                  f"no valid frame from the host within its watchdog time, 1 s by default) after "
                                  f"{len(samples)} samples; the host or the link to {device.url} stalled")
            if device.now() > deadline:
                raise DeviceError(f"rig at {device.url} sent no samples past cycle {total} "
                                  f"({len(samples)} samples in all)")
        device.stop()
        device.telemetry(False)
        samples += device.take_samples()
        cyc = np.array([s.cycle for s in samples if s.running])
        phase = np.array([s.phase_ms for s in samples if s.running]) / period_ms
        force = np.array([s.value for s in samples if s.running], dtype=float) / counts_per_newton
        keep = (cyc >= settle_cycles) & (cyc < total) & ~((cyc == 0) & (phase == 0))
        used[r] = int(keep.sum())
        counts = np.array([s.value for s in samples if s.running], dtype=np.int64)
        for name, v in (("repeat", np.full(cyc.size, r + 1)), ("cycle", cyc), ("phase", phase), ("force", force),
                        ("counts", counts), ("used", keep),
                        ("time", np.array([s.t_us for s in samples if s.running], dtype=float) * 1e-6)):
            raw[name].append(v)
        for c in range(cycles):
            sel = keep & (cyc == settle_cycles + c)
            if sel.any():
                cycle_thrust[r, c] = force[sel].mean()
        bins = np.minimum((phase[keep] * n_bins).astype(int), n_bins - 1)
        for b in range(n_bins):
            sel = bins == b
            if sel.any():
                profile[r, b] = force[keep][sel].mean()
        log.info("repeat %d/%d: tare %d counts, %d samples, cycle means %s N", r + 1, repeats, tare,
                 used[r], np.array2string(cycle_thrust[r], precision=4))
        if progress:
            progress(r + 1, repeats)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a repeat without samples stays NaN
        repeat_thrust = np.nanmean(cycle_thrust, axis=1)
        repeat_spread = np.nanstd(cycle_thrust, axis=1)
        mean_thrust = float(np.nanmean(cycle_thrust))
    spread = float(np.std(repeat_thrust, ddof=1)) if repeats > 1 else 0.0
    ds = xr.Dataset(
        {
            "cycle_thrust": (("repeat", "cycle"), cycle_thrust,
                             {"units": "N", "long_name": "mean thrust of each cycle"}),
            "repeat_thrust": ("repeat", repeat_thrust, {"units": "N", "long_name": "mean thrust of each repeat"}),
            "repeat_spread": ("repeat", repeat_spread,
                              {"units": "N", "long_name": "standard deviation over a repeat's cycles"}),
            "mean_thrust": ((), mean_thrust, {"units": "N", "long_name": "mean thrust over all cycles"}),
            "spread": ((), spread, {"units": "N", "long_name": "standard deviation of the repeat means"}),
            "profile": (("repeat", "phase"), profile, {"units": "N", "long_name": "mean thrust over the stroke"}),
            "samples": ("repeat", used, {"units": "1", "long_name": "samples used of each repeat"}),
            # Load-cell counts are a number: CF's "1", with what they count in the long name.
            "tare_counts": ("repeat", tares, {"units": "1", "long_name": "load-cell zero of each repeat [counts]"}),
            **{f"raw_{k}": ("raw", np.concatenate(v), {"units": u, "long_name": n}) for (k, v), (u, n) in zip(
                raw.items(), (("1", "repeat of the raw sample, 1-based"), ("s", "board time of the raw sample"),
                              ("1", "raw load-cell reading net of the tare [counts]"),
                              ("N", "raw force: counts / counts_per_newton"),
                              ("1", "the board's stroke cycle of the raw sample, 0-based"),
                              ("1", "stroke phase of the raw sample (fraction of the period)"),
                              ("1", "the raw sample is inside the measured cycles")))},
        },
        coords={
            "repeat": ("repeat", np.arange(1, repeats + 1), {"units": "1", "long_name": "repeat, 1-based"}),
            "cycle": ("cycle", np.arange(1, cycles + 1), {"units": "1", "long_name": "measured cycle, 1-based"}),
            "phase": ("phase", (np.arange(n_bins) + 0.5) / n_bins,
                      {"units": "1", "long_name": "phase bin centre (fraction of the period)"}),
        },
        attrs={
            "rise_s": stroke.rise, "fall_s": stroke.fall, "hold_s": stroke.hold,
            "amplitude_deg": math.degrees(stroke.amplitude), "shape": stroke.shape,
            "counts_per_newton": float(counts_per_newton), "settle_cycles": settle_cycles,
            "tare_samples": int(tare_samples),
            "device": device.url,
            **({"width_mm": float(geometry_mm[0]), "length_mm": float(geometry_mm[1])} if geometry_mm else {}),
        },
    )
    return ds


def summary(ds: xr.Dataset) -> dict:
    """The numbers of a measurement, for JSON."""
    return {
        "stroke": {k: ds.attrs[k] for k in ("rise_s", "fall_s", "hold_s", "amplitude_deg", "shape")},
        "device": ds.attrs["device"],
        "counts_per_newton": ds.attrs["counts_per_newton"],
        "mean_thrust_N": float(ds.mean_thrust),
        "spread_N": float(ds.spread),
        "repeat_thrust_N": [float(x) for x in ds.repeat_thrust.values],
        "cycle_thrust_N": [[float(x) for x in row] for row in ds.cycle_thrust.values],
        "samples": [int(x) for x in ds.samples.values],
    }
