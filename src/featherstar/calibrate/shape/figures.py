"""Figures of shape fits (matplotlib, the [plot] extra; written atomically): measured and fitted
centrelines overlaid at a few phases of the stroke, and the tip angle over one cycle."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from featherstar.calibrate.predict import SeriesFit
from featherstar.figures import pyplot, save_figure

#: Series drawn per figure (the first ones) and frames per series in the shapes figure.
MAX_SERIES = 6
PHASES = 6


def _grid(plt, n: int, width: float = 3.6, height: float = 3.0):
    cols = min(3, n)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(width * cols, height * rows), squeeze=False)
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    return fig, axes.ravel()


def _phase(f: SeriesFit, t: np.ndarray) -> np.ndarray:
    return np.mod((t - f.offset_s) / f.period_s, 1.0)


def shapes_overlaid(fits: Sequence[SeriesFit], path: Path) -> Path:
    """Per shape series, PHASES frames spread over the stroke (the seen frame nearest each of PHASES
    even phases): measured points (dots) and the fitted model's centreline at the same time (line)."""
    plt = pyplot()
    chosen = [f for f in fits if f.kind == "shape" and f.series.points is not None][:MAX_SERIES]
    fig, axes = _grid(plt, len(chosen))
    for ax, f in zip(axes, chosen):
        s = f.series
        pts = s.points if s.points is not None else np.zeros((0, 0, 2))
        seen = np.flatnonzero(np.isfinite(pts).all(axis=-1).any(axis=-1))
        ph = _phase(f, s.time_s[seen])
        colours = plt.cm.viridis(np.linspace(0, 1, PHASES))
        for c, target in zip(colours, np.arange(PHASES) / PHASES):
            k = seen[int(np.argmin(np.abs(np.angle(np.exp(2j * np.pi * (ph - target))))))]
            line = f.model.centreline(f.offset_s, s.time_s[k])
            ax.plot(1e3 * line[:, 0], 1e3 * line[:, 1], "-", color=c, lw=1.8)
            ax.plot(1e3 * pts[k, :, 0], 1e3 * pts[k, :, 1], "o", color=c, ms=3,
                    label=f"phase {_phase(f, s.time_s[k:k + 1])[0]:.2f}")
        ax.set_title(f"{s.label}\n{Path(s.source).name}", fontsize=8)
        ax.set_xlabel("x from the root [mm]", fontsize=7)
        ax.set_ylabel("z [mm]", fontsize=7)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
    fig.suptitle("shapes: dots measured, lines the fitted model", fontsize=9)
    return save_figure(fig, path, dpi=110)


def tip_angle_cycle(fits: Sequence[SeriesFit], path: Path) -> Path:
    """Per series, the tip angle [deg] over one stroke cycle: every measured frame at its phase
    (fitted or recorded stroke start), the fitted model's line (a shape series' measured tip angle
    is the direction of its last two points)."""
    plt = pyplot()
    chosen = list(fits)[:MAX_SERIES]
    fig, axes = _grid(plt, len(chosen), 3.8, 2.8)
    for ax, f in zip(axes, chosen):
        s = f.series
        if s.tip_angle_rad is not None:
            meas = s.tip_angle_rad
        else:
            pts = s.points if s.points is not None else np.zeros((0, 2, 2))
            d = pts[:, -1] - pts[:, -2]
            meas = np.arctan2(d[:, 1], d[:, 0])
        dense = f.offset_s + np.linspace(0.0, f.period_s, 240, endpoint=False)
        model = f.model.tip(np.array([f.offset_s]), times=dense)[0]
        ax.plot(_phase(f, s.time_s), np.degrees(meas), ".", ms=3, color="tab:red",
                label="measured")
        ax.plot(_phase(f, dense), np.degrees(model), "-", color="tab:gray", lw=1.8, label="fitted model")
        ax.set_title(f"{s.label}: stroke start {f.offset_s:.3f} s" + (" (fitted)" if f.fitted_offset else ""),
                     fontsize=8)
        ax.set_xlabel("stroke phase [period]", fontsize=7)
        ax.set_ylabel("tip angle [deg]", fontsize=7)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
    return save_figure(fig, path, dpi=110)
