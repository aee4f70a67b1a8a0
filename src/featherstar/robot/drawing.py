"""Pictures of a configuration: a top view of the rings (PNG) and a terminal rendering."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from featherstar.figures import pyplot, save_figure
from featherstar.robot.configuration import Configuration
from featherstar.robot.wrench import wrench


#: Marker of each layer (by position), largest first, so rings at one radius show every layer.
LAYER_MARKERS = (("o", 12), ("s", 8), ("^", 7), ("D", 5))


def _ring_radius(config: Configuration, j: int) -> float:
    """Radius [m] of layer j's ring: its slots' largest radius (the body's reference arm if none)."""
    return max((s.radius for s in config.robot.layers[j].slots), default=0.0) or config.robot.reference_arm


def draw_top_view(config: Configuration, ax=None, title: str | None = None, show_wrench: bool = True):
    """Draw the top view (looking down the thrust axis) on ``ax``; returns the axes.

    Every layer is drawn at its own radius [m], each with its colour and marker (layers at one
    radius overlap: the larger marker is the lower layer). Filled markers: attached feathers;
    hollow with a cross: detached or empty slots. Each slot is labelled with its number in its
    layer, layer j's labels a little further out. The legend has one entry per layer (colour,
    marker, radius) and one for "detached / empty", whatever the configuration.
    """
    plt = pyplot()
    from matplotlib.lines import Line2D

    if ax is None:
        _, ax = plt.subplots(figsize=(4, 4))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    handles = []
    k = 0
    for j, layer in enumerate(config.robot.layers):
        rr = _ring_radius(config, j)
        c = colours[j % len(colours)]
        marker, ms = LAYER_MARKERS[min(j, len(LAYER_MARKERS) - 1)]
        t = np.linspace(0, 2 * np.pi, 200)
        ax.plot(rr * np.cos(t), rr * np.sin(t), color=c, lw=0.8, alpha=0.5)
        for i, slot in enumerate(layer.slots):
            x, y = slot.radius * math.cos(slot.angle), slot.radius * math.sin(slot.angle)
            on = config.attached[k]
            k += 1
            if on:
                ax.plot([0.35 * x, x], [0.35 * y, y], color=c, lw=1.0, alpha=0.6)
                ax.plot(x, y, marker, color=c, ms=ms)
            else:
                ax.plot(x, y, marker, mfc="white", mec=c, ms=ms)
                ax.plot(x, y, "x", color=c, ms=0.6 * ms)
            f = 1.22 + 0.16 * j
            ax.annotate(str(i + 1), (x, y), xytext=(f * x, f * y), ha="center", va="center",
                        fontsize=7, color=c, textcoords="data")
        handles.append(Line2D([], [], ls="none", marker=marker, color=c, ms=0.7 * ms,
                              label=f"{layer.name} (r = {rr * 1000:.0f} mm)"))
    handles.append(Line2D([], [], ls="none", marker="x", color="0.3", mfc="white", ms=6, label="detached / empty"))
    if show_wrench:
        w = wrench(config)
        arm = config.robot.reference_arm
        # torque vector (roll about x, pitch about y), drawn in units of one feather's thrust x arm
        ax.annotate("", xy=(w.tau_roll / max(config.robot.layer_thrusts.max(), 1e-12) * 0.3,
                            w.tau_pitch / max(config.robot.layer_thrusts.max(), 1e-12) * 0.3),
                    xytext=(0, 0), arrowprops=dict(arrowstyle="->", color="k"))
        ax.text(0, -0.25 * arm, f"T={w.T_tot:.3g} N\npitch={w.tau_pitch:.3g}\nroll={w.tau_roll:.3g} N m",
                ha="center", va="top", fontsize=6)
    lim = max(_ring_radius(config, j) for j in range(config.robot.n_layers)) * (1.45 + 0.16 * config.robot.n_layers)
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.set_xlabel("body x [m]")
    ax.set_ylabel("body y [m]")
    ax.set_title(title if title is not None else str(config), fontsize=9)
    ax.legend(handles=handles, fontsize=6, loc="upper right")
    return ax


def save_top_view(config: Configuration, path: str | Path, title: str | None = None) -> Path:
    """Write the top view of ``config`` as a PNG at ``path`` (atomically)."""
    plt = pyplot()

    fig, ax = plt.subplots(figsize=(4.2, 4.2))
    draw_top_view(config, ax, title)
    return save_figure(fig, path, dpi=120, format="png")


def save_grid(configs: list[Configuration], titles: list[str], path: str | Path, cols: int = 4) -> Path:
    """Several top views in one PNG (the report's Figure 9 / 10 panels)."""
    plt = pyplot()

    rows = max(1, math.ceil(len(configs) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 3.3 * rows), squeeze=False)
    for ax in axes.ravel()[len(configs):]:
        ax.axis("off")
    for ax, c, t in zip(axes.ravel(), configs, titles):
        draw_top_view(c, ax, t)
    return save_figure(fig, path, dpi=110, format="png")


def terminal_view(config: Configuration, size: int = 9) -> str:
    """Text top view: one ring per layer side by side; slot number = attached, ``x`` = empty.

    Rows run from +y (top) to -y; columns from -x to +x, as in the PNG.
    """
    blocks = []
    for j, layer in enumerate(config.robot.layers):
        h, w = size, 2 * size + 1
        grid = [[" "] * w for _ in range(h)]
        grid[h // 2][w // 2] = "+"
        start = sum(config.robot.slots_per_layer[:j])
        for i, slot in enumerate(layer.slots):
            col = int(round(w // 2 + (w // 2 - 1) * math.cos(slot.angle)))
            row = int(round(h // 2 - (h // 2) * math.sin(slot.angle)))
            label = str(i + 1) if config.attached[start + i] else "x"
            for n, ch in enumerate(label):
                if 0 <= col + n < w:
                    grid[row][col + n] = ch
        title = f"{layer.name or f'layer {j + 1}'}".center(w)
        blocks.append([title] + ["".join(r) for r in grid])
    lines = ["   ".join(parts) for parts in zip(*blocks)]
    wr = wrench(config)
    lines.append(f"attached {config}  ({config.n_attached}/{config.robot.n_slots}); number = feather, x = empty; "
                 f"top view, +y up, +x right")
    lines.append(f"wrench at layer thrusts {config.robot.layer_thrusts.tolist()} N: T_tot = {wr.T_tot:.4g} N, "
                 f"tau_pitch = {wr.tau_pitch:.4g} N m, tau_roll = {wr.tau_roll:.4g} N m")
    return "\n".join(lines)
