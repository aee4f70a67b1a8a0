"""Figures of one simulated feather: thrust over time, bent shapes through a stroke, animation.

All take the Dataset of ``featherstar.feather.simulate`` for one design and write atomically.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np

from featherstar.figures import pyplot, save_figure
from featherstar.io import atomic_path


def plot_thrust(ds, path: str | Path, title: str = "") -> Path:
    """Thrust and root angle over time with the cycle means; PNG (or any matplotlib format)."""
    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    t = ds.time.values
    ax1.plot(t, ds.thrust.values * 1e3, lw=1, label="thrust")
    period = float(ds.period)
    for c, mean in zip(ds.cycle.values, ds.cycle_mean_thrust.values):
        ax1.hlines(mean * 1e3, (c - 1) * period, c * period, colors="C3", lw=2,
                   label="cycle mean" if c == 1 else None)
    ax1.set_ylabel("thrust [mN]")
    ax1.legend(loc="upper right")
    ax1.grid(alpha=0.3)
    ax2.plot(t, np.degrees(ds.commanded_angle.values), "k--", lw=1, label="commanded")
    ax2.plot(t, np.degrees(ds.root_angle.values), lw=1, label="root")
    ax2.set_ylabel("root angle [deg]")
    ax2.set_xlabel("time [s]")
    ax2.legend(loc="upper right")
    ax2.grid(alpha=0.3)
    if title:
        ax1.set_title(title)
    return save_figure(fig, path, dpi=120)


def plot_shape_strip(ds, path: str | Path, frames: int = 10) -> Path:
    """Side view of the bent feather at ``frames`` instants of the last cycle, overlaid and coloured."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    shape = ds.shape.values
    idx = np.linspace(0, shape.shape[0] - 1, frames).astype(int)
    cmap = plt.get_cmap("viridis")
    t0 = float(ds.frame_time.values[0])
    for j, i in enumerate(idx):
        pts = shape[i][~np.isnan(shape[i, :, 0])]
        ax.plot(pts[:, 0] * 1e3, pts[:, 1] * 1e3, "-o", ms=2, color=cmap(j / max(frames - 1, 1)),
                label=f"t = {float(ds.frame_time.values[i]) - t0:.2f} s")
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("z [mm]")
    ax.set_title("feather shape through the last stroke")
    ax.legend(fontsize=6, loc="lower left", ncol=2)
    ax.grid(alpha=0.3)
    return save_figure(fig, path, dpi=120)


def check_animation_path(path: str | Path) -> str:
    """The lower-case suffix of an animation path; ValueError unless it can be written here."""
    suffix = Path(path).suffix.lower()
    if suffix not in (".gif", ".mp4", ".png"):
        raise ValueError(f"animation file must end in .gif, .mp4 or .png, got {str(path)!r}")
    if suffix == ".mp4":
        from matplotlib.animation import FFMpegWriter

        if not FFMpegWriter.isAvailable():
            raise ValueError(f"writing {str(path)!r} needs ffmpeg on PATH (e.g. apt-get install ffmpeg); "
                             "a .gif needs nothing more")
    return suffix


def animate_stroke(ds, path: str | Path, fps: int = 25,
                   progress: Callable[[int, int], None] | None = None) -> Path:
    """Animate the last cycle's shape as a GIF (Pillow) or MP4 (needs ffmpeg on PATH); a ``.png``
    path gets the strip of frames instead. ``progress(done, total)`` is called after each frame
    is drawn into the file."""
    path = Path(path)
    suffix = check_animation_path(path)
    if suffix == ".png":
        return plot_shape_strip(ds, path)
    plt = pyplot()
    from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter

    shape = ds.shape.values
    length = float(ds.length)
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.set_xlim(-0.2 * length * 1e3, 1.1 * length * 1e3)
    ax.set_ylim(-1.0 * length * 1e3, 0.5 * length * 1e3)
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("z [mm]")
    (line,) = ax.plot([], [], "-o", ms=3)
    label = ax.set_title("")
    t0 = float(ds.frame_time.values[0])

    def draw(i):
        pts = shape[i][~np.isnan(shape[i, :, 0])]
        line.set_data(pts[:, 0] * 1e3, pts[:, 1] * 1e3)
        label.set_text(f"t = {float(ds.frame_time.values[i]) - t0:.2f} s, thrust "
                       f"{float(ds.thrust.values[-shape.shape[0] + i]) * 1e3:.1f} mN")
        return line, label

    anim = FuncAnimation(fig, draw, frames=shape.shape[0], blit=False)
    with atomic_path(path) as tmp:
        anim.save(tmp, writer=PillowWriter(fps=fps) if suffix == ".gif" else FFMpegWriter(fps=fps),
                  progress_callback=(lambda i, n: progress(i + 1, n)) if progress else None)
    plt.close(fig)
    return path
