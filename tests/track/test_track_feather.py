"""featherstar track feather on a synthetic side view with a known centreline."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

from featherstar.cli import main
from featherstar.track import render

TIP_DEFLECTION_M = 1e-3   # issue 10's target
NODE_RMS_M = 2e-3         # centreline points against the truth at the same arc-length fraction
PX_PER_M = 2000.0         # 640 x 360 view of 0.32 m: 0.5 mm per pixel


@pytest.fixture(scope="module")
def feather_video(video_dir):
    t = np.arange(30) / 30.0                      # one flap cycle at 1 Hz, 30 fps
    shapes = render.feather_shapes(t)
    path = video_dir / "feather.mp4"
    render.render_feather(path, t, shapes, fps=30, px_per_m=PX_PER_M, seed=11)
    return path, t, shapes


def test_feather_tip_and_shape(feather_video, tmp_path, capsys):
    path, t, shapes = feather_video
    out = tmp_path / "f"
    assert main(["track", "feather", str(path), "--root", "120,180", "--scale", str(PX_PER_M), "--out", str(out),
                 "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["frames_lost"] == 0
    with xr.open_dataset(out / "shape.nc", engine="h5netcdf") as ds:
        assert ds["shape"].dims == ("frame", "node", "axis") and list(ds["axis"].values) == ["x", "z"]
        np.testing.assert_allclose(ds["frame_time"].values, t, atol=1e-6)
        err = ds["tip_deflection"].values - shapes[:, -1, 1]
        assert np.abs(err).max() <= TIP_DEFLECTION_M
        frac = np.linspace(0, 1, shapes.shape[1])
        nodes = np.linspace(0, 1, ds.sizes["node"])
        truth = np.stack([np.stack([np.interp(nodes, frac, sh[:, k]) for k in range(2)], axis=1) for sh in shapes])
        assert np.sqrt(np.mean(np.sum((ds["shape"].values - truth) ** 2, axis=-1))) <= NODE_RMS_M
        assert ds["length"].values.mean() == pytest.approx(0.12, rel=0.02)
    assert (out / "feather_tip.png").stat().st_size > 0


def test_feather_bad_root(feather_video, tmp_path, capsys):
    out = tmp_path / "never"
    assert main(["track", "feather", str(feather_video[0]), "--root", "5000,10", "--scale", "2000",
                 "--out", str(out)]) == 2
    assert "outside the 640 x 360 frame" in capsys.readouterr().err
    assert main(["track", "feather", str(feather_video[0]), "--root", "1", "--scale", "2000", "--out", str(out)]) == 2
    assert "--root needs 2 finite" in capsys.readouterr().err
    assert not out.exists()


def test_feather_design_flags_make_shape_nc_self_describing(feather_video, tmp_path, capsys):
    # With --design and --stroke-start-s, calibrate feather reads the video's design and stroke
    # start from shape.nc (no --shape-design, no fitted offset).
    from featherstar.calibrate.shape.data import read_shape_nc

    path, _, _ = feather_video
    out = tmp_path / "d"
    assert main(["track", "feather", str(path), "--root", "120,180", "--scale", str(PX_PER_M), "--out", str(out),
                 "--design", "40,120,0.1,0.5,0", "--stroke-shape", "linear", "--stroke-start-s", "0.25"]) == 0
    with xr.open_dataset(out / "shape.nc", engine="h5netcdf") as ds:
        assert (ds.attrs["width_mm"], ds.attrs["length_mm"], ds.attrs["rise_s"]) == (40.0, 120.0, 0.1)
        assert ds.attrs["shape"] == "linear" and ds.attrs["stroke_start_s"] == 0.25
    series = read_shape_nc(out / "shape.nc")
    assert (series.width_mm, series.length_mm) == (40.0, 120.0)
    assert series.stroke.shape == "linear" and series.stroke.rise == pytest.approx(0.1)
    assert series.offset_s == pytest.approx(0.25)


def test_feather_bad_design_exits_2_before_tracking(feather_video, tmp_path, capsys):
    out = tmp_path / "never"
    for flags, message in ((["--design", "40,120,0.1"], "--design needs WIDTH_MM"),
                           (["--design", "40,120,0.1,0.5,x"], "--design: every value must be a number"),
                           (["--stroke-shape", "linear"], "give --design with it")):
        assert main(["track", "feather", str(feather_video[0]), "--root", "120,180", "--scale", "2000",
                     "--out", str(out), *flags]) == 2
        assert message in capsys.readouterr().err
    assert not out.exists()


def test_feather_video_is_plausible(feather_video, tmp_path, capsys):
    """The rig video passes check_plausible with room to spare (its numbers in the summary)."""
    from featherstar.track.feather import MAX_BRANCHING, MAX_LENGTH_SPREAD

    path, _, _ = feather_video
    assert main(["track", "feather", str(path), "--root", "120,180", "--scale", str(PX_PER_M), "--out",
                 str(tmp_path / "f"), "--design", "40,120,0.1,0.5,0", "--json"]) == 0
    p = json.loads(capsys.readouterr().out)["plausibility"]
    assert p["seen"] == 30 and p["detached"] == 0 and p["root_gap_px"] is None
    assert p["branching"] < MAX_BRANCHING / 4
    assert (p["length_p95_m"] - p["length_p5_m"]) < MAX_LENGTH_SPREAD / 4 * p["length_m"]
    assert p["length_m"] == pytest.approx(p["design_length_m"], rel=0.02) and p["design_length_m"] == 0.12


def _refused(args, tmp_path, capsys) -> str:
    out = tmp_path / "never"
    assert main(["track", "feather", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert not out.exists()   # refused before anything is written
    return " ".join(err.split())


def test_feather_of_another_length_than_the_design_is_refused(feather_video, tmp_path, capsys):
    from featherstar.track.feather import LENGTH_TOLERANCE

    path = str(feather_video[0])
    err = _refused([path, "--root", "120,180", "--scale", str(PX_PER_M), "--design", "40,30,0.1,0.5,0"],
                   tmp_path, capsys)
    assert "the tracked 'feather' is 120 mm long, the design's feather is 30 mm" in err
    assert f"more than {100 * LENGTH_TOLERANCE:.0f} % apart; is --scale/--ruler right?" in err
    # a scale twice too large halves the tracked length: refused against the right design too
    err = _refused([path, "--root", "120,180", "--scale", str(2 * PX_PER_M), "--design", "40,120,0.1,0.5,0"],
                   tmp_path, capsys)
    assert "the tracked 'feather' is 60 mm long, the design's feather is 120 mm" in err
    assert main(["track", "feather", "--help"]) == 0
    assert f"by over {100 * LENGTH_TOLERANCE:.0f} %" in " ".join(capsys.readouterr().out.split())


def test_root_off_the_feather_finds_no_feather(feather_video, tmp_path, capsys):
    """A root 30 px below the feather's: every frame's nearest dark object is beyond MAX_ROOT_GAP_PX
    (the feather's root moves only along its flap, not 30 px), so none is taken for the feather."""
    err = _refused([str(feather_video[0]), "--root", "120,210", "--scale", str(PX_PER_M)], tmp_path, capsys)
    assert "no feather was found next to --root 120,210 in any of the 30 frames" in err
    assert "px from it, more than 10 px" in err


def test_swim_video_is_refused_as_a_feather(small_video, tmp_path, capsys):
    """A swim video (the robot seen from above, render_swim) with --root on the robot's first
    position: it once came out as a feather with no frame lost."""
    from track_helpers import SMALL

    path, truth = small_video
    u = truth.x[0] * SMALL["px_per_m"] - 0.5
    v = SMALL["height"] - 0.5 - truth.y[0] * SMALL["px_per_m"]
    args = [str(path), "--root", f"{u:.0f},{v:.0f}", "--scale", str(SMALL["px_per_m"])]
    err = _refused(args, tmp_path, capsys)
    assert "this does not look like a side view of one feather on the rig" in err
    assert "the shape is not a chain from the root" in err
    assert "its length changes from" in err
    assert "use `featherstar track swim`" in err
    # with the design of its feathers (50 mm, render_swim's feather_l) the length is named against it
    err = _refused([*args, "--design", "40,50,0.1,0.5,0"], tmp_path, capsys)
    assert "the design's feather is 50 mm" in err and "the tracked 'feather' is" in err
