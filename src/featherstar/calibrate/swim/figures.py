"""Figures of ``calibrate swim``: measured vs fitted trajectories and speeds, per data file."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from featherstar.calibrate.swim.data import SwimTrajectory
from featherstar.calibrate.swim.fit import Alignment
from featherstar.figures import pyplot, save_figure


def trajectories_figure(trajs: Sequence[SwimTrajectory], alignments: Sequence[Alignment], path: str | Path) -> Path:
    """One row per file, one panel per observed axis: measured positions (dots, dropped frames
    absent) and the fitted swim moved into the data's frame (line), in mm against the file's time."""
    plt = pyplot()
    ncol = max(len(t.axes) for t in trajs)
    fig, axes = plt.subplots(len(trajs), ncol, figsize=(4.2 * ncol, 2.8 * len(trajs)), squeeze=False)
    for row, (tr, al) in enumerate(zip(trajs, alignments)):
        for col, a in enumerate(tr.axes):
            ax = axes[row, col]
            ax.plot(tr.time, 1e3 * tr.position[:, a], ".", ms=2.5, color="0.4", label="measured")
            ax.plot(tr.time, 1e3 * al.simulated[:, a], "-", lw=1.2, color="C3", label="fitted")
            ax.set_xlabel("time [s] (file clock)")
            ax.set_ylabel(f"{'xyz'[a]} [mm]")
            if col == 0:
                ax.set_title(tr.label, fontsize=8, loc="left")
            if row == 0 and col == 0:
                ax.legend(fontsize=7)
        for col in range(len(tr.axes), ncol):
            axes[row, col].axis("off")
    return save_figure(fig, path, dpi=120)


def measured_speed(tr: SwimTrajectory) -> tuple[np.ndarray, np.ndarray]:
    """Mid-times (k,) [s] and speeds (k,) [m/s] on the observed axes from consecutive samples with
    every observed axis finite (a dropped frame breaks a pair; nothing is interpolated)."""
    p = tr.position[:, list(tr.axes)]
    ok = np.isfinite(p).all(axis=1)
    i = np.flatnonzero(ok[:-1] & ok[1:])
    dt = tr.time[i + 1] - tr.time[i]
    v = np.linalg.norm(p[i + 1] - p[i], axis=1) / dt
    return 0.5 * (tr.time[i] + tr.time[i + 1]), v


def speed_figure(trajs: Sequence[SwimTrajectory], alignments: Sequence[Alignment], path: str | Path) -> Path:
    """Per file: the measured speed in the observed axes (finite differences, noisy) and the fitted
    swim's speed in the same axes [mm/s] against the file's time."""
    plt = pyplot()
    fig, axes = plt.subplots(len(trajs), 1, figsize=(6.5, 2.8 * len(trajs)), squeeze=False)
    for ax, tr, al in zip(axes[:, 0], trajs, alignments):
        tm, vm = measured_speed(tr)
        ax.plot(tm, 1e3 * vm, ".", ms=2.5, color="0.4", label="measured (differences)")
        vs = np.linalg.norm(al.sim_velocity[:, list(tr.axes)], axis=1)
        ax.plot(tr.time, 1e3 * vs, "-", lw=1.2, color="C3", label="fitted")
        ax.set_xlabel("time [s] (file clock)")
        ax.set_ylabel(f"speed in {''.join('xyz'[a] for a in tr.axes)} [mm/s]")
        ax.set_title(tr.label, fontsize=8, loc="left")
        ax.legend(fontsize=7)
    return save_figure(fig, path, dpi=120)
