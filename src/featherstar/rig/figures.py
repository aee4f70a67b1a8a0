"""Figures of rig measurements, after the source's Figure 5 (measured thrust, mean and spread)."""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np
import xarray as xr

from featherstar.figures import pyplot, save_figure
from featherstar.stroke import Stroke, stroke_angle


def plot_measurement(ds: xr.Dataset, path: str | os.PathLike) -> Path:
    """Two panels: (a) mean thrust per cycle of every repeat with each repeat's mean and spread
    and the overall mean +- spread; (b) thrust over the stroke (mean over repeats, band = their
    range) with the commanded angle. Written atomically to ``path`` (PNG, PDF, ...)."""
    plt = pyplot()

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    mn = ds.cycle_thrust.values * 1e3
    rep = ds.repeat.values
    for i, r in enumerate(rep):
        ax1.plot(np.full(mn.shape[1], r) + np.linspace(-0.25, 0.25, mn.shape[1]), mn[i], ".", color="0.6")
    ax1.errorbar(rep, ds.repeat_thrust.values * 1e3, yerr=ds.repeat_spread.values * 1e3, fmt="o", capsize=4,
                 color="C0", label="repeat mean ± s.d. over cycles")
    m, s = float(ds.mean_thrust) * 1e3, float(ds.spread) * 1e3
    ax1.axhline(m, color="C1", label=f"mean {m:.2f} mN ± {s:.2f} (s.d. of repeats)")
    ax1.axhspan(m - s, m + s, color="C1", alpha=0.2)
    ax1.set_xlabel("repeat")
    ax1.set_ylabel("mean thrust per cycle [mN]")
    ax1.set_xticks(rep)
    ax1.legend(fontsize=8)
    a = ds.attrs
    ax1.set_title(f"(a) rise {a['rise_s']:g} s, fall {a['fall_s']:g} s, hold {a['hold_s']:g} s", fontsize=10)

    ph = ds.phase.values
    prof = ds.profile.values * 1e3
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # empty phase bins stay gaps
        mid, lo, hi = np.nanmean(prof, axis=0), np.nanmin(prof, axis=0), np.nanmax(prof, axis=0)
    ax2.plot(ph, mid, ".-", color="C0", label="thrust (mean of repeats)")
    ax2.fill_between(ph, lo, hi, color="C0", alpha=0.25, label="range over repeats")
    ax2.set_xlabel("stroke phase [period]")
    ax2.set_ylabel("thrust [mN]")
    twin = ax2.twinx()
    stroke = Stroke.from_deg(a["rise_s"], a["fall_s"], a["hold_s"], a["amplitude_deg"], a["shape"])
    x = np.linspace(0, 1, 200)
    twin.plot(x, np.degrees(stroke_angle(stroke, x * stroke.period)), "--", color="0.4", label="commanded angle")
    twin.set_ylabel("commanded angle [deg]")
    ax2.legend(loc="upper right", fontsize=8)
    ax2.set_title("(b) thrust over one stroke", fontsize=10)
    return save_figure(fig, path, dpi=120)


def plot_comparison(measurements: list[xr.Dataset], path: str | os.PathLike,
                    labels: list[str] | None = None) -> Path:
    """Several measurements side by side, as the source's Figure 5 compares controllers: a bar
    per measurement (mean thrust) with its spread (s.d. of the repeat means) and the repeat
    means as dots. Labels default to "rise/fall/hold" in seconds."""
    plt = pyplot()

    if not measurements:
        raise ValueError("plot_comparison needs at least one measurement")
    default_labels = labels is None
    if labels is None:
        labels = [f"{d.attrs['rise_s']:g}/{d.attrs['fall_s']:g}/{d.attrs['hold_s']:g}" for d in measurements]
    if len(labels) != len(measurements):
        raise ValueError(f"need one label per measurement: {len(measurements)} measurements, {len(labels)} labels")
    fig, ax = plt.subplots(figsize=(max(4, 1.2 * len(measurements) + 2), 4))
    x = np.arange(len(measurements))
    means = [float(d.mean_thrust) * 1e3 for d in measurements]
    spreads = [float(d.spread) * 1e3 for d in measurements]
    ax.bar(x, means, yerr=spreads, capsize=5, color="C0", alpha=0.7, label="mean ± s.d. of repeats")
    for i, d in enumerate(measurements):
        reps = d.repeat_thrust.values * 1e3
        ax.plot(np.full(reps.shape, x[i]) + np.linspace(-0.15, 0.15, reps.size), reps, "k.", ms=4)
    ax.axhline(0, color="0.5", lw=0.8)
    ax.set_xticks(x)
    ax.set_xticklabels(labels, rotation=30 if len(labels) > 4 else 0)
    if default_labels:
        ax.set_xlabel("stroke rise/fall/hold [s]")
    ax.set_ylabel("mean thrust [mN]")
    ax.legend(fontsize=8)
    return save_figure(fig, path, dpi=120)
