"""Every netCDF the package writes carries CF-style units and long_name on every variable and the
global attributes (Conventions, featherstar_version, model_version, history; firmware_version
where a board was involved).

Each command that writes a netCDF is run with quick settings into a temporary folder, and every
file it wrote is read back. A new variable without units or long_name fails here; so does a
writer that calls ``to_netcdf`` itself instead of ``featherstar.netcdf.write_netcdf``.
"""

from __future__ import annotations

import datetime
import re
import shlex
from pathlib import Path

import pytest
import xarray as xr

from featherstar import __version__
from featherstar.cli import main
from featherstar.feather.simulate import MODEL_VERSION
from featherstar.netcdf import CONVENTIONS, GLOBAL_ATTRS, history_line, missing_attrs

SRC = Path(__file__).resolve().parents[2] / "src" / "featherstar"
STROKE = ["--rise", "0.1", "--fall", "0.2", "--hold", "0"]
SMALL_SWEEP = """
[grid]
width_mm = [30, 40]

[options]
cycles = 1
elements = 3
"""


def _check(path: Path, argv: list[str], firmware: bool = False) -> xr.Dataset:
    """Read ``path`` back; assert the attributes; return the loaded Dataset."""
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        ds = ds.load()
    assert missing_attrs(ds) == [], f"{path.name}: variables without units or long_name"
    for name in [*ds.coords, *ds.data_vars]:  # "" is not a unit: "1" for dimensionless
        assert ds[name].attrs["units"].strip() and ds[name].attrs["long_name"].strip(), name
    for key in GLOBAL_ATTRS:
        assert key in ds.attrs, f"{path.name}: no global attribute {key}"
    assert ds.attrs["Conventions"] == CONVENTIONS
    assert ds.attrs["featherstar_version"] == __version__
    assert ds.attrs["model_version"] == MODEL_VERSION
    stamp, command = ds.attrs["history"].splitlines()[0].split(": ", 1)
    datetime.datetime.strptime(stamp, "%Y-%m-%dT%H:%M:%SZ")
    assert command == shlex.join(["featherstar", *argv]), "history is the command line, as a shell would take it"
    assert ("firmware_version" in ds.attrs) == firmware
    if firmware:
        assert re.fullmatch(r"\d+\.\d+\.\d+", ds.attrs["firmware_version"])
    return ds


def _run(argv: list[str]) -> None:
    assert main(argv) == 0, argv


def test_feather_thrust(tmp_path):
    argv = ["feather", "thrust", "--width-mm", "40", "--length-mm", "80", "--elements", "3", "--cycles", "1",
            *STROKE, "--out", str(tmp_path / "run.nc"), "--json"]
    _run(argv)
    ds = _check(tmp_path / "run.nc", argv)
    assert ds.time.dims == ("sample",)


def test_sweep(tmp_path, capsys):
    config = tmp_path / "grid.toml"
    config.write_text(SMALL_SWEEP)
    argv = ["sweep", "--config", str(config), "--out", str(tmp_path / "s"), "--no-figures", "--json"]
    _run(argv)
    _check(tmp_path / "s" / "sweep.nc", argv)


def test_swim_with_an_event(tmp_path):
    argv = ["swim", "--duration", "0.5", "--detach", "0.2:1:1", "--out", str(tmp_path / "w"), "--json"]
    _run(argv)
    ds = _check(tmp_path / "w" / "trajectory.nc", argv)
    assert ds.sizes["event"] == 1
    for name in ("velocity_body", "velocity_world", "event_time", "layer_mean_thrust"):
        assert ds[name].attrs["units"] and ds[name].attrs["long_name"]


def test_rig_measure_on_the_twin(tmp_path):
    argv = ["rig", "measure", "--port", "sim://?rig=1", *STROKE, "--cycles", "1", "--repeats", "1",
            "--out", str(tmp_path / "r"), "--json"]
    _run(argv)
    _check(tmp_path / "r" / "rig_measurement.nc", argv, firmware=True)


@pytest.fixture(scope="module")
def videos(tmp_path_factory):
    pytest.importorskip("cv2", reason="the video extra: pip install 'featherstar[video]'")
    pytest.importorskip("imageio_ffmpeg", reason="the video extra: pip install 'featherstar[video]'")
    import numpy as np

    from featherstar.track import render

    folder = tmp_path_factory.mktemp("videos")
    swim = folder / "swim.mp4"
    render.render_swim(swim, *render.arc_path(1.0, 30, start=(0.3, 0.25)), fps=30, seed=5, body_r=0.06,
                       width=640, height=360, px_per_m=640.0)
    feather = folder / "feather.mp4"
    t = np.arange(15) / 30.0
    render.render_feather(feather, t, render.feather_shapes(t), fps=30, px_per_m=2000.0, seed=11)
    return swim, feather


def test_track_swim_and_feather(videos, tmp_path):
    swim, feather = videos
    log = tmp_path / "session.jsonl"  # a console session: the video's start, then a detachment
    log.write_text('{"t": 100.0, "mono": 0.0, "kind": "video_start"}\n'
                   '{"t": 100.5, "mono": 0.5, "kind": "event", "text": "detached 1:4", '
                   '"event": "DETACHED", "arg": 4}\n')
    argv = ["track", "swim", str(swim), "--scale", "640", "--events-log", str(log), "--out", str(tmp_path / "t")]
    _run(argv)
    assert _check(tmp_path / "t" / "track.nc", argv).sizes["event"] >= 1
    argv = ["track", "feather", str(feather), "--root", "120,180", "--scale", "2000", "--out", str(tmp_path / "f")]
    _run(argv)
    _check(tmp_path / "f" / "shape.nc", argv)


def test_every_writer_goes_through_the_helper():
    """One place writes netCDF (featherstar/netcdf.py); a writer of its own would escape these checks."""
    offenders = [str(p.relative_to(SRC)) for p in SRC.rglob("*.py")
                 if p.name != "netcdf.py" and ".to_netcdf(" in p.read_text(encoding="utf-8")]
    assert offenders == []


def test_history_line_and_missing_attrs():
    when = datetime.datetime(2025, 1, 31, 12, 0, 0, tzinfo=datetime.timezone.utc)
    assert history_line("featherstar swim --out r", when) == "2025-01-31T12:00:00Z: featherstar swim --out r"
    with pytest.raises(ValueError, match="command line"):
        history_line("  ")
    ds = xr.Dataset({"a": ("x", [1.0], {"units": "m", "long_name": "a"}), "b": ("x", [2.0], {"units": ""})},
                    coords={"x": ("x", [0], {"units": "1"})})
    assert missing_attrs(ds) == ["x (long_name)", "b (units)", "b (long_name)"]
