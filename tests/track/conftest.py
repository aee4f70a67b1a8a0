"""Synthetic videos shared by the track tests (rendered once per session, seeded)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

pytest.importorskip("cv2", reason="the video extra: pip install 'featherstar[video]'")
pytest.importorskip("imageio_ffmpeg", reason="the video extra: pip install 'featherstar[video]'")

sys.path.insert(0, str(Path(__file__).parent))  # for track_helpers

from track_helpers import SMALL

from featherstar.track import render

@pytest.fixture(scope="session")
def video_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("videos")


@pytest.fixture(scope="session", params=[30, 60], ids=["30fps", "60fps"])
def arc_video(request, video_dir):
    """A 1280 x 720, 1 m view: a 2.5 s pulsing arc with the ArUco marker (the accuracy case)."""
    fps = request.param
    path = video_dir / f"arc{fps}.mp4"
    truth = render.render_swim(path, *render.arc_path(2.5, fps), fps=fps, seed=fps)
    return path, truth


@pytest.fixture(scope="session")
def small_video(video_dir):
    """640 x 360, 30 fps, 2 s, ArUco marker visible throughout (CLI tests)."""
    path = video_dir / "small.mp4"
    truth = render.render_swim(path, *render.arc_path(2.0, 30, start=(0.3, 0.25)), fps=30, seed=5,
                                  body_r=0.06, **SMALL)
    return path, truth


@pytest.fixture(scope="session")
def no_marker_video(video_dir):
    path = video_dir / "nomarker.mp4"
    truth = render.render_swim(path, *render.arc_path(2.5, 30, start=(0.25, 0.25), speed=0.08), fps=30,
                                  seed=6, marker=False, body_r=0.06, **SMALL)
    return path, truth


@pytest.fixture(scope="session")
def occluded_video(video_dir):
    path = video_dir / "occluded.mp4"
    truth = render.render_swim(path, *render.arc_path(2.5, 30, start=(0.3, 0.25)), fps=30, seed=7,
                                  occlude=(1.0, 1.5), body_r=0.06, **SMALL)
    return path, truth


@pytest.fixture(scope="session")
def leaving_video(video_dir):
    """Swims straight out through the right edge of the frame at 0.2 m/s."""
    path = video_dir / "leaving.mp4"
    t, x, y, h, s = render.arc_path(2.0, 30, start=(0.72, 0.3), heading0_deg=0.0, speed=0.2, pulse=0.0,
                                       turn_deg_s=0.0)
    truth = render.render_swim(path, t, x, y, h, s, fps=30, seed=8, body_r=0.06, **SMALL)
    return path, truth
