"""Figures of swims: top and side views with events marked, speed over time, an animation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from featherstar.figures import pyplot, save_figure
from featherstar.io import atomic_path


def _events(ax, ds: xr.Dataset, i: int, j: int) -> None:
    """Mark the run's events with x on ``ax`` (axes i, j of the position) and label them. A label
    already on these axes at about the same place (another run shedding the same slot at the same
    time) is not repeated; other labels near earlier ones are stacked below them with a leader
    line, so that labels never print over each other."""
    from matplotlib.text import OffsetFrom

    t = ds["time"].values
    pos = ds["position"].values
    placed = ax.__dict__.setdefault("_featherstar_event_labels", [])  # (x, y, text, annotation)
    near = 0.04 * max(float(np.ptp(pos[:, i])), float(np.ptp(pos[:, j])), 1e-3)  # [m]
    for te, kind, layer, slot in zip(ds.event_time.values, ds.event_kind.values, ds.event_layer.values,
                                     ds.event_slot.values):
        k = int(np.searchsorted(t, te))
        k = min(k, len(t) - 1)
        x, y = float(pos[k, i]), float(pos[k, j])
        label = f"L{layer}S{slot}" if kind == "detach" else f"{kind} L{layer}"
        text = f"{label} @{te:g}s"
        ax.plot(x, y, "kx", ms=7)
        close = [p for p in placed if abs(p[0] - x) <= near and abs(p[1] - y) <= near]
        if any(p[2] == text for p in close):
            continue
        if close:  # stacked under the first label of the cluster, whatever this point's own offset
            ann = ax.annotate(text, (x, y), fontsize=6, xytext=(0, -9 * len(close)),
                              textcoords=OffsetFrom(close[0][3], (0, 0), unit="points"),
                              arrowprops=dict(arrowstyle="-", lw=0.4, color="0.4"))
        else:
            ann = ax.annotate(text, (x, y), fontsize=6, xytext=(4, 3), textcoords="offset points")
        placed.append((x, y, text, ann))


def plot_paths(runs: dict[str, xr.Dataset], path: str | Path, title: str = "", goal=None) -> Path:
    """Top (x-y) and side (x-z) views of several runs in one PNG, events marked with x; ``goal``
    (3,) [m], if given, drawn as a star in both views."""
    plt = pyplot()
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
    return save_figure(fig, path, dpi=110, format="png")


def plot_speed(runs: dict[str, xr.Dataset], path: str | Path, title: str = "") -> Path:
    """Speed [mm/s] over time of several runs, events as vertical lines."""
    plt = pyplot()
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
    return save_figure(fig, path, dpi=110, format="png")


def plot_bars(labels: list[str], values_mm_s: dict[str, list[float]], path: str | Path, title: str = "",
              errors_mm_s: dict[str, list[float]] | None = None) -> Path:
    """Grouped bar chart: one group per label, one bar per series (e.g. servo off / on); a series
    in ``errors_mm_s`` gets error bars (e.g. one standard deviation over seeded runs)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.6))
    n = len(values_mm_s)
    x = np.arange(len(labels))
    errors_mm_s = errors_mm_s or {}
    for k, (series, vals) in enumerate(values_mm_s.items()):
        ax.bar(x + (k - (n - 1) / 2) * 0.8 / n, vals, 0.8 / n, label=series, yerr=errors_mm_s.get(series),
               capsize=2 if series in errors_mm_s else 0)
    ax.set_xticks(x, labels, fontsize=7, rotation=20)
    ax.set_ylabel("mean downward speed [mm/s]")
    ax.legend(fontsize=7)
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3, axis="y")
    return save_figure(fig, path, dpi=110, format="png")


def _body_frames(ds: xr.Dataset) -> np.ndarray:
    """(n, 3, 3) body -> world rotation matrices of the run's quaternions."""
    w, x, y, z = ds["quaternion"].values.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1)], axis=1)


def plot_3d(runs: dict[str, xr.Dataset], path: str | Path, title: str = "", every_s: float = 1.0,
            arrow_m: float | None = None) -> Path:
    """3-D paths of several runs with the thrust axis drawn every ``every_s`` seconds (arrows of
    ``arrow_m`` m, default a tenth of the largest extent), events marked with x."""
    plt = pyplot()
    fig = plt.figure(figsize=(6.4, 5.4))
    ax = fig.add_subplot(projection="3d")
    allp = np.vstack([ds["position"].values for ds in runs.values()])
    span = float(max(np.ptp(allp, axis=0).max(), 0.05))
    arrow = arrow_m or 0.1 * span
    for name, ds in runs.items():
        t, p, a = ds["time"].values, ds["position"].values, ds["thrust_axis"].values
        line, = ax.plot(p[:, 0], p[:, 1], p[:, 2], lw=1.1, label=name)
        k = np.searchsorted(t, np.arange(t[0], t[-1] + 1e-9, every_s))
        k = k[k < len(t)]
        ax.quiver(p[k, 0], p[k, 1], p[k, 2], a[k, 0], a[k, 1], a[k, 2], length=arrow, color=line.get_color(),
                  lw=0.8, arrow_length_ratio=0.3)
        for te in ds.event_time.values:
            i = min(int(np.searchsorted(t, te)), len(t) - 1)
            ax.scatter(p[i, 0], p[i, 1], p[i, 2], marker="x", color="k", s=25)
    c = 0.5 * (allp.max(axis=0) + allp.min(axis=0))
    for setter, ci in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), c):
        setter(ci - 0.55 * span, ci + 0.55 * span)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m] (up)")
    ax.legend(fontsize=6, loc="upper left")
    ax.set_title(title + f"\narrows: thrust axis every {every_s:g} s", fontsize=8)
    return save_figure(fig, path, dpi=110, format="png")


def animate(ds: xr.Dataset, path: str | Path, frames: int = 60, fps: int = 15, robot=None) -> Path:
    """GIF of the top view, ``frames`` frames: the path so far and the robot drawn at its attitude
    (the body disc and every attached feather, projected on the x-y plane; ``robot`` is the run's
    ``featherstar.robot.layout.Robot``, default the preset named in the run's attrs), or only the
    body axis when the robot cannot be found. In a coupled run (``--feathers flexible``) each
    feather is drawn from its root to its chain's tip as it bends; otherwise at rest, radially."""
    plt = pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter

    p = ds["position"].values
    ax_w = ds["thrust_axis"].values
    shape = _robot_shape(ds, robot)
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
    disc, = ax.plot([], [], "-", color="0.3", lw=1.2)
    feathers = [ax.plot([], [], "-", color="tab:orange", lw=2.2)[0] for _ in range(len(shape[1]) if shape else 0)]
    txt = ax.text(0.02, 0.95, "", transform=ax.transAxes, fontsize=7)
    frames_R = _body_frames(ds) if shape else None
    t_all = ds["time"].values

    def update(k):
        i = idx[k]
        trail.set_data(p[: i + 1, 0], p[: i + 1, 1])
        if shape:
            ring, lines, shed_at = shape
            R = frames_R[i]
            d = p[i] + ring @ R.T
            disc.set_data(d[:, 0], d[:, 1])
            for ln, (seg, t_off) in zip(feathers, zip(lines, shed_at)):
                if t_all[i] >= t_off:
                    ln.set_data([], [])
                    continue
                s = p[i] + (seg if seg.ndim == 2 else seg[i]) @ R.T    # (time, 2, 3): a chain's root to tip
                ln.set_data(s[:, 0], s[:, 1])
            a = ax_w[i] * 0.06
        else:
            a = ax_w[i] * 0.1 * span
        body.set_data([p[i, 0], p[i, 0] + a[0]], [p[i, 1], p[i, 1] + a[1]])
        txt.set_text(f"t = {t_all[i]:.1f} s, {int(ds['n_attached'].values[i])} feathers")
        return [trail, body, disc, txt, *feathers]

    anim = FuncAnimation(fig, update, frames=frames, blit=False)
    with atomic_path(path) as tmp:
        anim.save(str(tmp), writer=PillowWriter(fps=fps))
    plt.close(fig)
    return Path(path)


def _robot_shape(ds: xr.Dataset, robot=None):
    """Body-frame outline of the robot of ``ds``: (disc (k, 3) [m], feather segments [(2, 3)] [m],
    the time each feather leaves [s] (inf if never)), or None when the robot is unknown."""
    from featherstar.robot.configuration import Configuration

    if robot is None:
        from featherstar.robot.description import load_robot

        name = str(ds.attrs.get("robot", ""))
        try:
            robot = load_robot(name)
        except ValueError:
            return None
    try:
        start = Configuration.parse(robot, str(ds.attrs["attached_start"]))
    except (KeyError, ValueError):
        return None
    th = np.linspace(0, 2 * np.pi, 41)
    radius = max(s.radius for layer in robot.layers for s in layer.slots)
    disc = np.stack([radius * np.cos(th), radius * np.sin(th), np.zeros_like(th)], axis=1)
    shed = {(int(l), int(s)): float(t) for t, k, l, s in zip(ds.event_time.values, ds.event_kind.values,
                                                             ds.event_layer.values, ds.event_slot.values)
            if k == "detach"}
    lines, times = [], []
    for ((j, layer, slot), on), (ln, sn) in zip(zip(robot.flat_slots, start.attached), robot.slot_numbers):
        if not on:
            continue
        root = np.asarray(slot.position, dtype=float)
        e = root - np.dot(root, slot.direction) * np.asarray(slot.direction)
        e = e / (np.linalg.norm(e) or 1.0)
        tip = _chain_tips(ds, ln, sn, root, e, np.asarray(slot.direction, dtype=float))
        lines.append(np.stack([root, root + layer.feather_length * e]) if tip is None else
                     np.stack([np.broadcast_to(root, tip.shape), tip], axis=1))
        times.append(shed.get((ln, sn), np.inf))
    return disc, lines, times


def _chain_tips(ds: xr.Dataset, layer: int, slot: int, root, e, n):
    """(time, 3) body-frame tip of the flexible chain of slot ``layer``:``slot`` in a coupled run
    (``feather_tip_position``: per feather when free, per layer on the rod), or None otherwise."""
    if "feather_tip_position" not in ds:
        return None
    tip = ds["feather_tip_position"]
    tip = tip.sel(feather=f"{layer}:{slot}") if "feather" in tip.dims else tip.sel(layer=layer)
    xz = np.nan_to_num(tip.transpose("time", "plane").values)
    return root + xz[:, :1] * e + xz[:, 1:] * n
