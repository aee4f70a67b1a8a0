"""Figures of calibration and comparison (matplotlib, the [plot] extra; written atomically)."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from featherstar.calibrate.data import Measurement
from featherstar.figures import pyplot, save_figure


def grouped_bars(measurements: Sequence[Measurement], simulated: Sequence[float] | np.ndarray, path: Path,
                 title: str = "measured vs simulated thrust") -> Path:
    """The source's Fig. 5 layout: geometries on the axis, one pair of bars (measured with its
    error bar of 2 standard errors, simulated hatched) per controller."""
    plt = pyplot()

    geoms = list(dict.fromkeys(m.geometry for m in measurements))
    ctrls = list(dict.fromkeys(m.controller for m in measurements))
    width = 0.8 / max(1, len(ctrls))
    fig, ax = plt.subplots(figsize=(max(6, 1.6 * len(geoms)), 4))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for j, c in enumerate(ctrls):
        xs, meas, err, sim = [], [], [], []
        for i, g in enumerate(geoms):
            for m, s in zip(measurements, simulated):
                if m.geometry == g and m.controller == c:
                    xs.append(i - 0.4 + width * (j + 0.5))
                    meas.append(m.thrust_N * 1e3)
                    err.append(2 * m.sigma_N * 1e3)
                    sim.append(s * 1e3)
        col = colours[j % len(colours)]
        ax.bar(np.array(xs) - width / 4, meas, width / 2, yerr=err, color=col, capsize=2,
               label=f"controller [{c[0]:g}, {c[1]:g}, {c[2]:g}] s measured")
        ax.bar(np.array(xs) + width / 4, sim, width / 2, color="none", edgecolor=col, hatch="//",
               label="simulated" if j == 0 else None)
    ax.set_xticks(range(len(geoms)), [f"{w:g} x {l:g}" for w, l in geoms])
    ax.set_xlabel("feather width x length [mm]")
    ax.set_ylabel("mean thrust [mN]")
    ax.set_title(title)
    ax.legend(fontsize=7)
    return save_figure(fig, path, dpi=120)


def profiles(measurements: Sequence[Measurement], model_profiles: Sequence[tuple[np.ndarray, np.ndarray] | None],
             path: Path) -> Path | None:
    """Measured (rig) thrust profiles over the stroke with the fitted model's last cycle overlaid."""
    pairs = [(m, m.profile_N, p) for m, p in zip(measurements, model_profiles)
             if m.profile_N is not None and p is not None]
    if not pairs:
        return None
    plt = pyplot()

    n = len(pairs)
    cols = min(5, n)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(3 * cols, 2.4 * rows), squeeze=False)
    for ax, (m, profile_N, (ph, th)) in zip(axes.ravel(), pairs):
        ax.plot(m.profile_phase, profile_N * 1e3, "o", ms=3, label="measured")
        ax.plot(ph, th * 1e3, "-", label="fitted model")
        ax.set_title(m.label, fontsize=8)
        ax.set_xlabel("phase [period]", fontsize=7)
        ax.set_ylabel("thrust [mN]", fontsize=7)
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    axes[0, 0].legend(fontsize=7)
    return save_figure(fig, path, dpi=120)


def posterior_corner(names: Sequence[str], samples: np.ndarray, path: Path, *, best: Sequence[float] | None = None,
                     jacobian_std: Sequence[float] | None = None) -> Path:
    """Corner plot of posterior ``samples`` (S, P) [edge units of ``names``], with the 2.5 / 50 /
    97.5 % quantiles dashed on the histograms and the least-squares point ``best`` marked; where
    ``jacobian_std`` is given, the Jacobian's 95 % interval (best +- 1.96 std) is shaded on each
    histogram for comparison. Drawn by the ``corner`` package (the ``calibrate`` extra)."""
    import corner

    plt = pyplot()
    samples = np.asarray(samples, float)
    p = samples.shape[1]
    fig = plt.figure(figsize=(2.6 * p + 1.2, 2.6 * p + 1.2))
    corner.corner(samples, fig=fig, labels=list(names), quantiles=[0.025, 0.5, 0.975], show_titles=True,
                  title_fmt=".4g", title_kwargs={"fontsize": 8}, label_kwargs={"fontsize": 9}, bins=30)
    axes = np.array(fig.axes).reshape(p, p)
    if best is not None:  # drawn here: corner's own ``truths`` fails for one parameter (corner 2.3)
        for i in range(p):
            axes[i, i].axvline(best[i], color="C3", lw=1)
            if jacobian_std is not None and np.isfinite(jacobian_std[i]):
                s = jacobian_std[i]
                axes[i, i].axvspan(best[i] - 1.96 * s, best[i] + 1.96 * s, color="C3", alpha=0.12, lw=0)
            for j in range(i):
                axes[i, j].plot(best[j], best[i], "s", color="C3", ms=4)
    fig.suptitle(f"posterior, {len(samples)} samples (red: least-squares point"
                 + (", its Jacobian 95 % interval shaded)" if jacobian_std is not None else ")"), fontsize=9)
    return save_figure(fig, path, dpi=110, tight=False)
