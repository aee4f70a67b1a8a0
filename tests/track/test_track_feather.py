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
