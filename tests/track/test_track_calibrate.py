"""--calibration: a checkerboard with known lens distortion (barrel, k1 < 0) gives back the plane.

The board and the swim are drawn through the same lens (featherstar.track.render.Lens) on a
1280 x 720 view of a 1 m tank; after undistortion and the board's homography the positions must
meet issue 10's target (RMS <= 2 mm) where the plain scale misses it by far.
"""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest
import xarray as xr

from track_helpers import refused

from featherstar.cli import main
from featherstar.track import render
from featherstar.track.camera import (
    Board,
    find_board,
    from_calibration,
    orient,
    parse_board,
)
from featherstar.track.scale import from_scale
from featherstar.track.swim import track_swim

POSITION_RMS_M = 2e-3
HEADING_DEG = 2.0
LENS = render.Lens(k1=-0.2, focal_px=1000.0)
BOARD = "11x6,0.065"
ORIGIN_M = (0.17, 0.12)          # the board's bottom-left inner corner on the tank plane


@pytest.fixture(scope="module")
def lens_case(video_dir):
    board = video_dir / "board.png"
    render.render_board(board, 11, 6, 0.065, ORIGIN_M, lens=LENS, seed=3)
    t, x, y, h, s = render.arc_path(2.0, 30, start=(0.15, 0.12), heading0_deg=20, speed=0.2, pulse=0.2,
                                    turn_deg_s=40)
    video = video_dir / "lens.mp4"
    truth = render.render_swim(video, t, x, y, h, s, fps=30, lens=LENS, seed=4)
    return board, video, truth


def _rms(ds, truth, offset=(0.0, 0.0)):
    ok = ds["quality"].values == 0
    f = ds["frame"].values[ok]
    e = np.hypot(ds["x"].values[ok] + offset[0] - truth.x[f], ds["y"].values[ok] + offset[1] - truth.y[f])
    return math.sqrt(np.mean(e ** 2)), int(ok.sum())


def test_calibration_removes_the_distortion(lens_case):
    board, video, truth = lens_case
    scale = from_calibration(board, BOARD)
    # the fitted distortion in pixels: k1 / f^2 of the nominal focal length equals the lens's
    assert scale.distortion[0] / scale.camera_matrix[0][0] ** 2 == pytest.approx(LENS.k1 / LENS.focal_px ** 2,
                                                                                 rel=0.05)
    assert scale.residual_px < 0.5 and scale.px_per_m == pytest.approx(1280, rel=0.05)
    ds = track_swim(video, scale)
    rms, n = _rms(ds, truth, ORIGIN_M)        # the plane's origin is the board's corner
    assert n == len(truth.t) and rms <= POSITION_RMS_M
    h_err = ds["heading"].values - np.degrees(truth.heading[ds["frame"].values])
    assert math.sqrt(np.mean(h_err ** 2)) <= HEADING_DEG
    assert ds.attrs["scale_method"] == "calibration" and len(ds.attrs["plane_homography"]) == 9
    plain, _ = _rms(track_swim(video, from_scale(truth.px_per_m)), truth)
    assert plain > 3 * POSITION_RMS_M          # without it the barrel distortion shows (~7 mm)


def test_board_orientation_is_fixed_by_the_image():
    g = np.stack(np.meshgrid(np.arange(4.0), np.arange(3.0)), axis=-1) * 10   # rows down the image
    g[..., 1] = 100 - g[..., 1]                                                # now rows go up
    for a in (g, g[::-1], g[:, ::-1], g.transpose(1, 0, 2)[::-1]):
        o = orient(a)
        np.testing.assert_allclose(o[0, 0], [0, 100])          # bottom-left first
        assert o[0, 1, 0] > o[0, 0, 0] and o[1, 0, 1] < o[0, 0, 1]   # x to the right, y up the image


def test_calibration_from_a_video(video_dir):
    path = video_dir / "board.mp4"
    render.render_board(path, 9, 5, 0.08, (0.16, 0.1), frames=3, seed=9)
    corners, size, frame = find_board(path, Board(9, 5, 0.08))
    assert corners.shape == (5, 9, 2) and size == (1280, 720) and frame == 0
    scale = from_calibration(path, "9x5,0.08")
    x, y = scale.to_world(np.array([639.5]), np.array([359.5]), 720)     # the image centre, no lens
    assert x[0] == pytest.approx(0.5 - 0.16, abs=1e-3) and y[0] == pytest.approx(0.28125 - 0.1, abs=1e-3)


def test_cli_calibration(lens_case, tmp_path, capsys):
    board, video, truth = lens_case
    out = tmp_path / "cal"
    assert main(["track", "swim", str(video), "--calibration", str(board), "--board", BOARD, "--out", str(out),
                 "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["scale_method"] == "calibration" and s["frames_lost"] == 0
    with xr.open_dataset(out / "track.nc", engine="h5netcdf") as ds:
        assert _rms(ds, truth, ORIGIN_M)[0] <= POSITION_RMS_M
        assert str(board) in ds.attrs["calibration_source"]



def test_no_board_found_is_refused(lens_case, tmp_path, capsys):
    _, video, _ = lens_case
    cap = cv2.VideoCapture(str(video))
    _, frame = cap.read()
    cap.release()
    plain = tmp_path / "no_board.png"
    cv2.imwrite(str(plain), frame)             # the swim's first frame: a robot, no board
    with pytest.raises(ValueError, match=r"no 11x6 checkerboard found in calibration '.*no_board.png'"):
        from_calibration(plain, BOARD)
    refused(tmp_path, capsys, [str(video), "--calibration", str(plain), "--board", BOARD],
             "no 11x6 checkerboard found in calibration")


def test_calibration_bad_input(lens_case, tmp_path, capsys):
    board, video, _ = lens_case
    refused(tmp_path, capsys, [str(video), "--calibration", str(board)], "needs --board")
    refused(tmp_path, capsys, [str(video), "--calibration", str(board), "--board", "11,6"], "COLSxROWS,SQUARE_M")
    refused(tmp_path, capsys, [str(video), "--calibration", str(board), "--board", "11x6,0"], "square size")
    refused(tmp_path, capsys, [str(video), "--board", BOARD, "--scale", "1000"], "--calibration, which is not given")
    refused(tmp_path, capsys, [str(video), "--calibration", str(tmp_path / "none.png"), "--board", BOARD],
             "does not exist")
    text = tmp_path / "notes.txt"
    text.write_text("not an image")
    refused(tmp_path, capsys, [str(video), "--calibration", str(text), "--board", BOARD],
             "neither an image nor a video")
    refused(tmp_path, capsys, [str(video), "--calibration", str(board), "--board", BOARD, "--scale", "1"],
             "exactly one of")
    small = tmp_path / "small.mp4"
    t, x, y, h, s = render.arc_path(0.3, 30, start=(0.3, 0.25))
    render.render_swim(small, t, x, y, h, s, fps=30, width=640, height=360, px_per_m=640.0)
    refused(tmp_path, capsys, [str(small), "--calibration", str(board), "--board", BOARD],
             "is for 1280 x 720 px frames")


def test_parse_board():
    assert parse_board("9x6,0.025") == Board(9, 6, 0.025)
    with pytest.raises(ValueError, match="at least 3 x 3"):
        parse_board("2x6,0.025")
