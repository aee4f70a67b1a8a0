"""Unit tests of the tracker's parts with hand-made inputs: link, smooth, scale, the extra."""

from __future__ import annotations

import numpy as np
import pytest

from featherstar.track import require
from featherstar.track.detect import CANDIDATE
from featherstar.track.link import EDGE, JUMP, LOST, OK, link
from featherstar.track.scale import from_ruler, from_scale
from featherstar.track.smooth import runs, savgol_velocity, window_frames


def _c(*rows):
    return np.array([(u, v, 0.0, s, mid, edge) for u, v, s, mid, edge in rows], CANDIDATE)


def test_link_follows_nearest_and_flags_jumps_lost_and_edges():
    frames = [
        _c((100, 100, 40, -1, False), (300, 300, 10, -1, False)),  # start: the largest
        _c((102, 100, 40, -1, False), (140, 100, 8, -1, False)),   # nearest of two
        _c(),                                                        # nothing seen
        _c((250, 250, 40, -1, False)),                               # 148 px away after 2 frames > 2 x 20
        _c((106, 101, 40, -1, True)),                                # cut by the edge
        _c((108, 101, 40, -1, False)),
    ]
    tr = link(frames, max_step_px=20)
    assert list(tr.quality) == [OK, OK, LOST, JUMP, EDGE, OK]
    assert tr.u[1] == 102 and np.isnan(tr.u[2:5]).all() and tr.u[5] == 108


def test_link_keeps_to_one_marker_id():
    frames = [_c((10, 10, 20, 7, False), (50, 50, 20, 3, False)), _c((12, 10, 20, 7, False)),
              _c((52, 50, 20, 3, False))]
    tr = link(frames, max_step_px=100, marker_id=3)
    assert tr.marker_id == 3 and list(tr.quality) == [OK, LOST, OK] and tr.u[2] == 52


def test_savgol_is_exact_on_a_parabola_and_never_bridges_gaps():
    # A quadratic is fitted exactly by a 2nd-order Savitzky-Golay filter: speed = |x'(t)|.
    dt = 0.01
    t = np.arange(100) * dt
    x = 0.1 * t + 0.5 * 0.2 * t ** 2
    y = np.zeros_like(t)
    x[40:43] = np.nan                                   # three lost frames
    vel = savgol_velocity(x, y, dt, 11)
    ok = np.isfinite(x)
    np.testing.assert_allclose(vel.vx[ok], (0.1 + 0.2 * t)[ok], rtol=1e-9)
    assert np.isnan(vel.speed[40:43]).all()
    short = np.full(100, np.nan)
    short[:5] = 1.0                                     # a run shorter than the window gets no speed
    assert np.isnan(savgol_velocity(short, short, dt, 11).speed).all()
    assert runs(np.isfinite(x)) == [(0, 40), (43, 100)]


def test_window_frames_is_odd_and_long_enough():
    assert window_frames(0.5, 1 / 30) == 15
    assert window_frames(0.5, 1 / 60) == 31
    assert window_frames(0.01, 1 / 30) == 5


def test_scale_conventions():
    s = from_scale(100.0)
    x, y = s.to_world(np.array([-0.5, 99.5]), np.array([99.5, -0.5]), height=100)
    np.testing.assert_allclose(x, [0.0, 1.0])  # left edge of the frame is x = 0
    np.testing.assert_allclose(y, [0.0, 1.0])  # bottom edge is y = 0, y up
    # an image direction pointing up the screen (dv < 0) is +90 deg in the world
    assert np.degrees(s.heading_to_world(50, 50, -np.pi / 2, 100)) == pytest.approx(90.0)
    assert from_ruler(0, 0, 30, 40, 0.5).px_per_m == pytest.approx(100.0)  # 3-4-5: 50 px over 0.5 m


def test_missing_extra_names_it():
    with pytest.raises(ImportError, match=r"featherstar\[video\]"):
        require("featherstar_no_such_module")
