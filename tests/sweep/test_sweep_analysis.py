"""Rankings and suggestions on a hand-made Dataset whose answers are known."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from featherstar.sweep.analysis import best_design, controller_stats, geometry_ranking
from featherstar.sweep.figures import all_figures
from featherstar.sweep.suggest import format_suggestion, suggest


@pytest.fixture
def synthetic() -> xr.Dataset:
    """thrust = width_mm * 1e-4 * c(rise, hold) with c: [0.1,0]=3, [0.1,1]=2, [0.5,0]=1, [0.5,1]=0.5."""
    widths = np.array([20.0, 30.0, 40.0])
    lengths = np.array([80.0, 120.0])
    rise = np.array([0.1, 0.5])
    hold = np.array([0.0, 1.0])
    c = np.array([[3.0, 2.0], [1.0, 0.5]])
    thrust = widths[:, None, None, None] * 1e-4 * c[None, None] * np.ones((1, 2, 1, 1))
    thrust[2, 1] *= 1.1  # 40 x 120 is the best geometry
    dims = ("width_mm", "length_mm", "rise_s", "hold_s")
    return xr.Dataset(
        {"mean_thrust": (dims, thrust), "periodic": (dims, np.ones(thrust.shape, bool))},
        coords={"width_mm": widths, "length_mm": lengths, "rise_s": rise, "hold_s": hold, "fall_s": 0.5,
                "amplitude_deg": 40.0},
    )


def test_best_design(synthetic):
    best = best_design(synthetic)
    assert (best["width_mm"], best["length_mm"], best["rise_s"], best["hold_s"],
            best["fall_s"]) == (40, 120, 0.1, 0, 0.5)
    assert best["mean_thrust_N"] == pytest.approx(40e-4 * 3 * 1.1)


def test_controller_stats_rank_by_mean_across_geometries(synthetic):
    stats = controller_stats(synthetic)
    assert [s["label"] for s in stats] == ["[0.1, 0.5, 0]", "[0.1, 0.5, 1]", "[0.5, 0.5, 0]", "[0.5, 0.5, 1]"]
    # Mean over the six geometries of width*1e-4*3 (with the 1.1 bonus on one): hand-computed.
    widths = np.array([20, 20, 30, 30, 40, 44.0])
    assert stats[0]["mean_N"] == pytest.approx(widths.mean() * 1e-4 * 3)
    assert stats[0]["std_N"] == pytest.approx(widths.std() * 1e-4 * 3)
    assert stats[-1]["min_N"] == pytest.approx(20e-4 * 0.5)


def test_geometry_ranking_and_suggest(synthetic):
    geoms = geometry_ranking(synthetic)
    assert [(g["width_mm"], g["length_mm"]) for g in geoms[:3]] == [(40, 120), (40, 80), (30, 80)]
    s = suggest(synthetic, k=2, controllers=2)
    assert [c["label"] for c in s["controllers"]] == ["[0.1, 0.5, 0]", "[0.1, 0.5, 1]", "[0.5, 0.5, 1]"]
    assert [c["role"] for c in s["controllers"]] == ["top", "top", "control"]
    assert len(s["designs"]) == 6
    control = [d for d in s["designs"] if d["role"] == "control"]
    assert control[0]["predicted_thrust_N"] == pytest.approx(40e-4 * 0.5 * 1.1)
    assert "(control)" in format_suggestion(s)
    with pytest.raises(ValueError, match="--suggest K"):
        suggest(synthetic, 0)


def test_all_diverged_is_refused(synthetic):
    bad = synthetic.copy()
    bad["mean_thrust"] = bad.mean_thrust * np.nan
    with pytest.raises(ValueError, match="all diverged"):
        best_design(bad)


def test_figures_without_a_width_length_grid(synthetic, tmp_path):
    one_d = synthetic.isel(length_mm=0, rise_s=0, hold_s=0)
    paths = all_figures(one_d, tmp_path)
    assert sorted(p.name for p in paths) == ["controllers.png", "controllers.svg", "parameters.png", "parameters.svg"]


def _captured(monkeypatch) -> list:
    """Replace figures.save_figure so the test can look inside each figure before it is closed."""
    from featherstar.sweep import figures as figures_mod

    figs = []
    real = figures_mod.save_figure

    def keep(fig, stem):
        figs.append((fig.axes[0].get_title(), [p for p in fig.axes[0].patches], fig.axes[0]))
        return real(fig, stem)

    monkeypatch.setattr(figures_mod, "save_figure", keep)
    return figs


def test_heatmap_marks_the_best_cell(synthetic, tmp_path, monkeypatch):
    from matplotlib.patches import Rectangle

    from featherstar.sweep.figures import heatmap

    figs = _captured(monkeypatch)
    paths = heatmap(synthetic, tmp_path / "heatmap")
    assert [p.suffix for p in paths] == [".png", ".svg"]
    title, patches, ax = figs[0]
    # Best of the synthetic grid: 40 x 120 mm, 40e-4 * 3 * 1.1 N = 13.2 mN. Rows are lengths
    # (80, 120), columns widths (20, 30, 40): the cell is row 1, column 2.
    assert "13.2 mN at 40 x 120 mm" in title, title
    boxes = [p for p in patches if isinstance(p, Rectangle) and not p.get_fill()]
    assert len(boxes) == 1 and boxes[0].get_xy() == (1.5, 0.5)


def test_controller_figure_names_best_and_worst(synthetic, tmp_path, monkeypatch):
    from featherstar.sweep.figures import controllers

    figs = _captured(monkeypatch)
    controllers(synthetic, tmp_path / "controllers")
    title, _, ax = figs[0]
    assert title.startswith("best [0.1, 0.5, 0]") and "worst [0.5, 0.5, 1]" in title, title
    assert [t.get_text() for t in ax.get_xticklabels()] == ["[0.1, 0.5, 0]", "[0.1, 0.5, 1]", "[0.5, 0.5, 0]",
                                                             "[0.5, 0.5, 1]"]


def test_figures_drawn_by_workers_equal_those_drawn_here(synthetic, tmp_path):
    """FigureJobs' forked workers write the same files, listed in the same order, as all_figures in
    this process (the PNGs byte for byte)."""
    from featherstar.sweep.figures import FigureJobs

    here = all_figures(synthetic, tmp_path / "here")
    with FigureJobs(synthetic, tmp_path / "workers", workers=2) as jobs:
        drawn = jobs.result()
    assert [p.name for p in drawn] == [p.name for p in here]
    assert [p.parent for p in drawn] == [tmp_path / "workers"] * len(here)
    for a, b in zip(here, drawn):
        if a.suffix == ".png":
            assert a.read_bytes() == b.read_bytes()
        assert b.stat().st_size > 1000


def test_a_workers_error_reaches_the_caller(synthetic, tmp_path):
    """A figure that cannot be written (its folder is a file) raises in result(), not in silence,
    and the worker's error comes back as the error drawing it here raises."""
    from featherstar.sweep.figures import FigureJobs

    blocker = tmp_path / "figures"
    blocker.write_text("not a folder")
    with pytest.raises(OSError) as here:
        FigureJobs(synthetic, blocker, workers=1).result()
    with pytest.raises(OSError) as workers:
        with FigureJobs(synthetic, blocker, workers=2) as jobs:
            jobs.result()
    assert type(workers.value) is type(here.value)


def _die(ds, stem):
    import os

    os._exit(3)  # a worker killed mid-figure (out of memory, a signal)


def test_a_worker_that_dies_raises_instead_of_hanging(synthetic, tmp_path, monkeypatch):
    from concurrent.futures.process import BrokenProcessPool

    from featherstar.sweep import figures

    monkeypatch.setattr(figures, "FIGURES", (("heatmap", figures.heatmap), ("controllers", _die),
                                             ("parameters", figures.parameters)))
    with pytest.raises(BrokenProcessPool):
        with figures.FigureJobs(synthetic, tmp_path / "figures", workers=2) as jobs:
            jobs.result()


def test_figures_are_forked_only_on_linux_with_agg(monkeypatch):
    """figure_workers: no fork (1, drawn here) off Linux or when a session chose another backend."""
    import sys

    import matplotlib

    from featherstar.sweep import figures

    monkeypatch.setattr(sys, "platform", "darwin")
    assert figures.figure_workers() == 1
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.setattr(matplotlib, "get_backend", lambda: "QtAgg")
    assert figures.figure_workers() == 1
    monkeypatch.setattr(matplotlib, "get_backend", lambda: "agg")
    assert 1 <= figures.figure_workers() <= len(figures.FIGURES)


def _blocks_in_a_write(ds, stem):
    """A figure whose worker is ended (SIGTERM) while its temporary file is open."""
    import os
    import threading

    from featherstar.io import atomic_path

    with atomic_path(stem.with_suffix(".png")) as tmp:
        tmp.write_bytes(b"half a figure")
        (stem.parent / f"started-{os.getpid()}").write_text("")
        for _ in range(2400):  # short waits: a signal taken by another thread of the worker (the result
            threading.Event().wait(0.05)  # queue's feeder) runs its handler only at the next bytecode
    return [stem.with_suffix(".png")]


def test_a_worker_ended_mid_figure_leaves_no_temporary_file(synthetic, tmp_path, monkeypatch):
    """SIGTERM (the worker's parent died: ``end_with_parent``; or the pool ends it) unwinds the atomic
    write under way, so its hidden temporary file goes, and the worker exits rather than waiting."""
    import os
    import signal
    import threading
    from concurrent.futures.process import BrokenProcessPool

    from featherstar.sweep import figures

    folder = tmp_path / "figures"
    monkeypatch.setattr(figures, "FIGURES", (("heatmap", figures.heatmap), ("controllers", _blocks_in_a_write),
                                             ("parameters", figures.parameters)))
    with pytest.raises(BrokenProcessPool):
        with figures.FigureJobs(synthetic, folder, workers=2) as jobs:
            for _ in range(2400):
                started = list(folder.glob("started-*")) if folder.is_dir() else []
                if started:
                    break
                threading.Event().wait(0.05)
            assert started, "the blocking figure never started"
            os.kill(int(started[0].name.split("-")[1]), signal.SIGTERM)
            jobs.result()
    assert [p.name for p in folder.iterdir() if p.name.startswith(".")] == []
