"""featherstar track swim on synthetic videos with known truth (tests/track/render.py).

Targets from issue 10 on a 1280 x 720 view of a 1 m tank: position RMS <= 2 mm, mean speed within
2 %, heading within 2 deg. Robustness cases use a 640 x 360 view to stay quick.
"""

from __future__ import annotations

import json
import logging
import math

import numpy as np
import pytest
import xarray as xr
from track_helpers import errors, refused

from featherstar.cli import main
from featherstar.track.scale import from_ruler, from_scale
from featherstar.track.swim import SwimTrackOptions, summary, track_swim

POSITION_RMS_M = 2e-3      # issue 10's target
SPEED_REL = 0.02           # issue 10's target, on the time mean
HEADING_DEG = 2.0          # issue 10's target, per frame and for the change over the run


def test_aruco_accuracy(arc_video):
    path, truth = arc_video
    ds = track_swim(path, from_scale(truth.px_per_m))
    s = summary(ds)
    assert ds.attrs["detector"] == "aruco" and s["frames_lost"] == 0
    # time from the container's stamps: frame i at i / fps
    np.testing.assert_allclose(ds["time"].values, truth.t[ds["frame"].values], atol=1e-6)
    e = errors(ds, truth)
    assert math.sqrt(np.mean(e ** 2)) <= POSITION_RMS_M
    assert abs(s["mean_speed_m_s"] / truth.speed.mean() - 1) <= SPEED_REL
    h_err = ds["heading"].values - np.degrees(truth.heading[ds["frame"].values])
    assert math.sqrt(np.mean(h_err ** 2)) <= HEADING_DEG  # RMS; single frames reach ~1.8 deg at 60 fps
    true_change = math.degrees(truth.heading[-1] - truth.heading[0])
    assert abs(s["heading_change_deg"] - true_change) <= HEADING_DEG
    assert ds["speed"].attrs["window_frames"] == ds.attrs["savgol_window_frames"] > 1


def test_ruler_gives_the_same_scale(small_video):
    path, truth = small_video
    # a ruler 0.5 m long along a row: 320 px at 640 px/m
    ds = track_swim(path, from_ruler(10, 50, 330, 50, 0.5))
    assert ds.attrs["scale_px_per_m"] == pytest.approx(640.0)
    assert math.sqrt(np.mean(errors(ds, truth) ** 2)) <= POSITION_RMS_M


def test_start_at_shifts_time_and_skips_frames(small_video):
    path, truth = small_video
    ds = track_swim(path, from_scale(640.0), SwimTrackOptions(start_at=0.5))
    first = int(ds["frame"].values[0])
    assert first == 15 and ds["time"].values[0] == pytest.approx(0.0, abs=1e-6)
    assert math.sqrt(np.mean(errors(ds, truth) ** 2)) <= POSITION_RMS_M


def test_marker_never_visible_falls_back_to_blob(no_marker_video, caplog):
    path, truth = no_marker_video
    with caplog.at_level(logging.WARNING, logger="featherstar.track"):
        ds = track_swim(path, from_scale(truth.px_per_m))
    assert "no ArUco marker" in caplog.text and "blob" in caplog.text
    s = summary(ds)
    assert s["detector"] == "blob" and s["heading_change_deg"] is None
    assert np.isnan(ds["heading"].values).all()
    assert math.sqrt(np.mean(errors(ds, truth) ** 2)) <= POSITION_RMS_M
    assert abs(s["mean_speed_m_s"] / truth.speed.mean() - 1) <= SPEED_REL


def test_explicit_aruco_without_marker_is_refused(no_marker_video):
    path, truth = no_marker_video
    with pytest.raises(ValueError, match="no ArUco marker .* in any of the 75 frames.*--detector blob"):
        track_swim(path, from_scale(truth.px_per_m), SwimTrackOptions(detector="aruco"))


def test_occlusion_is_flagged_not_interpolated(occluded_video):
    path, truth = occluded_video
    ds = track_swim(path, from_scale(truth.px_per_m))
    f = ds["frame"].values
    hidden = ~truth.visible[f]
    q = ds["quality"].values
    assert hidden.sum() == 16                       # 0.5 s at 30 fps, both ends inclusive
    assert (q[hidden] != 0).all()                   # every occluded frame flagged ...
    assert np.isnan(ds["x"].values[q != 0]).all()   # ... and NaN, not filled in
    assert np.isnan(ds["speed"].values[hidden]).all()
    assert summary(ds)["frames_lost"] == int((q != 0).sum()) >= 16
    assert (q[~hidden] == 0).mean() > 0.95
    assert math.sqrt(np.mean(errors(ds, truth) ** 2)) <= POSITION_RMS_M


@pytest.mark.parametrize("detector", ["aruco", "blob"])
def test_leaving_the_frame(leaving_video, detector):
    path, truth = leaving_video
    ds = track_swim(path, from_scale(truth.px_per_m), SwimTrackOptions(detector=detector))
    q = ds["quality"].values
    ok = q == 0
    u = ds["u"].values
    assert ok[:10].sum() >= 8 and not ok[-20:].any()  # tracked until it reaches the edge, then flagged
    assert (u[ok] < truth.width).all()             # no position outside the image
    if detector == "blob":
        assert (q == 3).any()                       # cut by the edge: flagged 'edge', not a biased centroid
    assert math.sqrt(np.mean(errors(ds, truth) ** 2)) <= POSITION_RMS_M


def test_cli_writes_track_summary_figures_and_annotation(small_video, tmp_path, capsys):
    path, truth = small_video
    out = tmp_path / "run"
    ann = tmp_path / "ann.mp4"
    code = main(["track", "swim", str(path), "--scale", "640", "--out", str(out), "--json",
                 "--annotate", str(ann)])
    assert code == 0
    s = json.loads(capsys.readouterr().out)
    for key in ("final_position_m", "mean_speed_m_s", "heading_change_deg", "duration_s", "frames_lost"):
        assert key in s
    assert s["frames_lost"] == 0 and s["detector"] == "aruco"
    for name in ("track.nc", "track_summary.json", "track_path.png", "track_speed.png"):
        assert (out / name).stat().st_size > 0
    with xr.open_dataset(out / "track.nc", engine="h5netcdf") as ds:
        assert ds["x"].attrs["units"] == "m" and ds["heading"].attrs["units"] == "deg"
        assert ds["quality"].attrs["flag_meanings"] == "ok lost jump edge"
        assert ds.sizes["time"] == len(truth.t)
    import cv2

    cap = cv2.VideoCapture(str(ann))
    assert cap.isOpened() and int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == len(truth.t)
    cap.release()



def test_bad_input_not_a_video(tmp_path, capsys):
    p = tmp_path / "notes.mp4"
    p.write_text("this is not a video\n")
    refused(tmp_path, capsys, [str(p), "--scale", "1000"], "is not a video")


def test_bad_input_no_frames(tmp_path, capsys):
    import cv2

    p = tmp_path / "empty.avi"
    w = cv2.VideoWriter(str(p), cv2.VideoWriter_fourcc(*"MJPG"), 30, (64, 64))
    w.release()
    refused(tmp_path, capsys, [str(p), "--scale", "1000"], "has no frames")


def test_bad_input_missing_file(tmp_path, capsys):
    refused(tmp_path, capsys, [str(tmp_path / "nope.mp4"), "--scale", "1000"], "does not exist")


@pytest.mark.parametrize("value", ["0", "nan", "-5", "inf", "1e308"])
def test_bad_scale(small_video, tmp_path, capsys, value):
    finite = value in ("0", "-5", "1e308")
    refused(tmp_path, capsys, [str(small_video[0]), "--scale", value],
            "argument --scale: " + ("px_per_m must be a finite number in (0, 1e+07]" if finite
                                    else f"expected a finite number, got {value!r}"))


@pytest.mark.parametrize("ruler, match", [("10,10,10,10,0.5", "zero length"),
                                          ("1,2,3,4,0", "ruler_m must be a finite number in (0, 100]"),
                                          ("1,2,3", "5 finite comma-separated numbers"),
                                          ("1,2,3,4,nan", "5 finite comma-separated numbers")])
def test_bad_ruler(small_video, tmp_path, capsys, ruler, match):
    refused(tmp_path, capsys, [str(small_video[0]), "--ruler", ruler], match)


def test_scale_and_ruler_together_refused(small_video, tmp_path, capsys):
    refused(tmp_path, capsys, [str(small_video[0]), "--scale", "640", "--ruler", "0,0,1,1,1"], "exactly one of")
