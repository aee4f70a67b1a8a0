"""featherstar compare swim: a tracked video against the simulation it was rendered from."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

from featherstar.cli import main
from featherstar.track import render

POSITION_RMS_M = 2e-3   # the tracker's target (issue 10): the same run must agree within it
SPEED_REL = 0.02


def _sim(speed=0.06, duration=2.0):
    """A trajectory Dataset in `featherstar swim`'s layout for the small video's arc, at 300 Hz."""
    t, x, y, h, s = render.arc_path(duration, 300, start=(0.3, 0.25), speed=speed)
    pos = np.stack([x, y, np.zeros_like(x)], axis=1)
    vel = np.stack([s * np.cos(h), s * np.sin(h), np.zeros_like(s)], axis=1)
    return xr.Dataset({"position": (("time", "xyz"), pos), "velocity_world": (("time", "xyz"), vel),
                       "speed": ("time", s), "yaw_turn": ("time", h - h[0])},
                      coords={"time": t, "xyz": ["x", "y", "z"]})


@pytest.fixture(scope="module")
def tracked(small_video, tmp_path_factory):
    out = tmp_path_factory.mktemp("cmp")
    assert main(["track", "swim", str(small_video[0]), "--scale", "640", "--out", str(out / "t")]) == 0
    return out


def _compare(tracked, sim, capsys, *extra):
    sim_path = tracked / "sim.nc"
    sim.to_netcdf(sim_path, engine="h5netcdf")
    code = main(["compare", "swim", "--track", str(tracked / "t" / "track.nc"), "--sim", str(sim_path),
                 "--json", *extra])
    assert code == 0
    return json.loads(capsys.readouterr().out)


def test_same_run_agrees_within_tracker_error(tracked, capsys):
    r = _compare(tracked, _sim(), capsys, "--out", str(tracked / "cmp.png"))
    assert r["rms_path_deviation_m"] <= POSITION_RMS_M
    assert abs(r["mean_speed_ratio"] - 1) <= SPEED_REL
    assert abs(r["heading_change_difference_deg"]) <= 2.0
    assert r["frames_compared"] == 60 and (tracked / "cmp.png").stat().st_size > 0


def test_different_run_reports_the_difference(tracked, capsys):
    r = _compare(tracked, _sim(speed=0.072), capsys)  # the simulation 20 % faster
    assert r["mean_speed_ratio"] == pytest.approx(1 / 1.2, rel=SPEED_REL)
    assert r["rms_path_deviation_m"] > 5 * POSITION_RMS_M  # 24 mm apart at the end of 2 s


def test_bad_files_refused(tracked, tmp_path, capsys):
    bad = tmp_path / "x.nc"
    bad.write_text("no")
    assert main(["compare", "swim", "--track", str(bad), "--sim", str(bad)]) == 2
    assert "is not a netCDF file" in capsys.readouterr().err
    _sim().to_netcdf(tmp_path / "s.nc", engine="h5netcdf")
    assert main(["compare", "swim", "--track", str(tmp_path / "s.nc"), "--sim", str(tmp_path / "s.nc")]) == 2
    assert "has no 'x'" in capsys.readouterr().err
