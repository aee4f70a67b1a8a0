"""featherstar compare feather: a simulated feather (feather thrust --out) rendered as a side
view, tracked, and compared with the same and with a softer simulation."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

from featherstar.cli import main
from featherstar.track import render
from featherstar.track.compare import _periodic_interp

TIP_DEFLECTION_M = 1e-3   # issue 10's target
FPS = 60


def _sim(path, modulus_gpa):
    assert main(["feather", "thrust", "--width-mm", "40", "--length-mm", "120", "--rise", "0.1", "--fall", "0.5",
                 "--hold", "0", "--cycles", "3", "--modulus-gpa", modulus_gpa, "--out", str(path)]) == 0
    return path


@pytest.fixture(scope="module")
def feather_case(tmp_path_factory):
    d = tmp_path_factory.mktemp("cmpf")
    run, soft = _sim(d / "run.nc", "1.3"), _sim(d / "soft.nc", "0.6")
    with xr.open_dataset(run, engine="h5netcdf") as sim:
        shape, period = sim["shape"].values, float(sim["period"])
        phase = (sim["frame_time"].values / period) % 1
    t = np.arange(round(2 * period * FPS)) / FPS          # two strokes; a stroke starts at video time 0
    render.render_feather(d / "side.mp4", t, _periodic_interp(t / period, phase, shape), fps=FPS, px_per_m=2000.0,
                          seed=3)
    assert main(["track", "feather", str(d / "side.mp4"), "--root", "120,180", "--scale", "2000",
                 "--out", str(d / "tr")]) == 0
    return d, run, soft


def _compare(capsys, d, sim, *extra):
    assert main(["compare", "feather", "--track", str(d / "tr" / "shape.nc"), "--sim", str(sim), "--json",
                 *extra]) == 0
    return json.loads(capsys.readouterr().out)


def test_same_run_agrees_within_tracker_error(feather_case, capsys):
    d, run, _ = feather_case
    capsys.readouterr()
    r = _compare(capsys, d, run, "--out", str(d / "cmp.png"))
    assert r["tip_deflection_rms_m"] <= TIP_DEFLECTION_M and r["tip_deflection_max_error_m"] <= 2 * TIP_DEFLECTION_M
    assert r["tip_angle_rms_deg"] <= 3.0 and r["shape_rms_m"] <= TIP_DEFLECTION_M
    assert r["frames_compared"] == 72 and r["offset_s"] == 0.0 and r["period_s"] == pytest.approx(0.6)
    assert (d / "cmp.png").stat().st_size > 0
    fit = _compare(capsys, d, run, "--fit-offset")          # the fitted offset finds the stroke start
    assert fit["offset_s"] == pytest.approx(0.0, abs=0.6 / 100) and fit["tip_deflection_rms_m"] <= TIP_DEFLECTION_M


def test_different_run_reports_the_difference(feather_case, capsys):
    d, _, soft = feather_case
    capsys.readouterr()
    r = _compare(capsys, d, soft, "--fit-offset")
    assert r["tip_deflection_rms_m"] > 5 * TIP_DEFLECTION_M and r["tip_angle_rms_deg"] > 10


def test_bad_input_refused(feather_case, tmp_path, capsys):
    d, run, _ = feather_case
    track = str(d / "tr" / "shape.nc")
    assert main(["compare", "feather", "--track", str(run), "--sim", str(run)]) == 2
    assert "track has no 'tip_angle'" in capsys.readouterr().err
    assert main(["compare", "feather", "--track", track, "--sim", track]) == 2
    assert "simulation has no 'period'" in capsys.readouterr().err
    assert main(["compare", "feather", "--track", track, "--sim", str(run), "--offset-s", "0.1", "--fit-offset"]) == 2
    assert "not both" in capsys.readouterr().err
    assert main(["compare", "feather", "--track", track, "--sim", str(run), "--offset-s", "nan"]) == 2
    assert "--offset-s: expected a finite number" in capsys.readouterr().err
