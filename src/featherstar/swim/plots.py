"""Figures of swims: top and side views with events marked, speed over time, an animation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from featherstar.io import atomic_path


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _events(ax, ds: xr.Dataset, i: int, j: int) -> None:
    t = ds["time"].values
    pos = ds["position"].values
    for te, kind, layer, slot in zip(ds.event_time.values, ds.event_kind.values, ds.event_layer.values,
                                     ds.event_slot.values):
        k = int(np.searchsorted(t, te))
        k = min(k, len(t) - 1)
        label = f"L{layer}S{slot}" if kind == "detach" else f"{kind} L{layer}"
        ax.plot(pos[k, i], pos[k, j], "kx", ms=7)
        ax.annotate(f"{label} @{te:g}s", (pos[k, i], pos[k, j]), fontsize=6, xytext=(3, 3), textcoords="offset points")


def plot_paths(runs: dict[str, xr.Dataset], path: str | Path, title: str = "", goal=None) -> Path:
    """Top (x-y) and side (x-z) views of several runs in one PNG, events marked with x; ``goal``
    (3,) [m], if given, drawn as a star in both views."""
    plt = _plt()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4.4))
    for name, ds in runs.items():
        p = ds["position"].values
        for ax, (i, j) in ((a1, (0, 1)), (a2, (0, 2))):
            line, = ax.plot(p[:, i], p[:, j], lw=1.2, label=name)
            ax.plot(p[0, i], p[0, j], "o", color=line.get_color(), ms=3)
            _events(ax, ds, i, j)
    if goal is not None:
        g = np.asarray(goal, dtype=float)
        for ax, (i, j) in ((a1, (0, 1)), (a2, (0, 2))):
            ax.plot(g[i], g[j], "*", color="crimson", ms=12, label="goal" if ax is a1 else None)
    for ax, lab in ((a1, ("x [m]", "y [m]")), (a2, ("x [m]", "z [m]"))):
        ax.set_xlabel(lab[0])
        ax.set_ylabel(lab[1])
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    a1.set_title("top view")
    a2.set_title("side view")
    a1.legend(fontsize=6, loc="best")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    return Path(path)


def plot_speed(runs: dict[str, xr.Dataset], path: str | Path, title: str = "") -> Path:
    """Speed [mm/s] over time of several runs, events as vertical lines."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 3.4))
    for name, ds in runs.items():
        line, = ax.plot(ds["time"].values, 1e3 * ds["speed"].values, lw=1.0, label=name)
        for te in ds.event_time.values:
            ax.axvline(te, color=line.get_color(), ls=":", lw=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("speed [mm/s]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    return Path(path)


def plot_bars(labels: list[str], values_mm_s: dict[str, list[float]], path: str | Path, title: str = "") -> Path:
    """Grouped bar chart: one group per label, one bar per series (e.g. servo off / on)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3.6))
    n = len(values_mm_s)
    x = np.arange(len(labels))
    for k, (series, vals) in enumerate(values_mm_s.items()):
        ax.bar(x + (k - (n - 1) / 2) * 0.8 / n, vals, 0.8 / n, label=series)
    ax.set_xticks(x, labels, fontsize=7, rotation=20)
    ax.set_ylabel("mean downward speed [mm/s]")
    ax.legend(fontsize=7)
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    return Path(path)


def animate(ds: xr.Dataset, path: str | Path, frames: int = 60, fps: int = 15) -> Path:
    """GIF of the top view: the path so far and the body axis, ``frames`` frames."""
    plt = _plt()
    from matplotlib.animation import FuncAnimation, PillowWriter

    p = ds["position"].values
    ax_w = ds["thrust_axis"].values
    idx = np.linspace(0, len(p) - 1, frames).astype(int)
    fig, ax = plt.subplots(figsize=(4, 4))
    span = max(np.ptp(p[:, 0]), np.ptp(p[:, 1]), 0.05)
    cx, cy = p[:, 0].mean(), p[:, 1].mean()
    ax.set_xlim(cx - span, cx + span)
    ax.set_ylim(cy - span, cy + span)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    trail, = ax.plot([], [], lw=1)
    body, = ax.plot([], [], "k-", lw=3)
    txt = ax.text(0.02, 0.95, "", transform=ax.transAxes, fontsize=7)

    def update(k):
        i = idx[k]
        trail.set_data(p[: i + 1, 0], p[: i + 1, 1])
        a = ax_w[i] * 0.1 * span
        body.set_data([p[i, 0] - a[0], p[i, 0] + a[0]], [p[i, 1] - a[1], p[i, 1] + a[1]])
        txt.set_text(f"t = {ds['time'].values[i]:.1f} s, {int(ds['n_attached'].values[i])} feathers")
        return trail, body, txt

    anim = FuncAnimation(fig, update, frames=frames, blit=False)
    with atomic_path(path) as tmp:
        anim.save(str(tmp), writer=PillowWriter(fps=fps))
    plt.close(fig)
    return Path(path)
