"""Rig measurement: against the twin (feather-simulator thrust) and the rig firmware in simavr."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

from device_boards import RIG_ELF, SimavrBoard
from featherstar.cli import main
from featherstar.device import Device, DeviceError
from featherstar.device.twin.loadcell import HX_BASE, HX_STEP
from featherstar.feather import FeatherParams, simulate
from featherstar.device.hx711 import DEFAULT_COUNTS_PER_NEWTON
from featherstar.rig import measure
from featherstar.stroke import Stroke

STROKE = Stroke.from_deg(0.1, 0.2, 0.0)   # period 0.3 s: short runs


#: Error of a cycle mean taken from 24 samples (80/s over a 0.3 s stroke) of a thrust that
#: changes sign within the stroke, against the simulator's time average: -0.3 .. +1.7 % over every
#: phase of the 12.5 ms sample clock against the stroke's start (worked out from the twin's
#: thrust curve in 0.5 ms steps; which phase a run gets depends on when START arrives); 3 % allowed.
SAMPLING_TOL = 0.03


def test_twin_rig_measures_the_simulated_thrust():
    # The twin's load cell reads the feather simulator; without noise the measurement (tare,
    # counts -> N, cycles cut on the board's phase stamps) must give back its mean thrust.
    truth = float(simulate(FeatherParams(width=0.04, length=0.12), STROKE, cycles=10).mean_thrust)
    with Device("sim://?rig=1&seed=3&noise_n=0") as d:
        ds = measure(d, STROKE, cycles=3, repeats=2)
    assert ds.cycle_thrust.shape == (2, 3) and np.all(np.isfinite(ds.cycle_thrust))
    assert list(ds.samples.values) == [72, 72]           # 80/s x 0.9 s per repeat
    assert abs(float(ds.mean_thrust) - truth) <= SAMPLING_TOL * abs(truth), (float(ds.mean_thrust), truth)
    assert np.all(np.abs(ds.cycle_thrust.values - truth) <= SAMPLING_TOL * abs(truth))
    # the spread of the repeat means is that sampling-phase effect alone
    assert float(ds.spread) <= SAMPLING_TOL * abs(truth)


def test_measure_refuses_the_robot_build():
    with Device("sim://") as d:
        with pytest.raises(DeviceError, match="rig build"):
            measure(d, STROKE, cycles=1, repeats=1)


def test_cli_rig_measure_saves_and_plots(tmp_path, capsys):
    out = tmp_path / "rig"
    rc = main(["rig", "measure", "--port", "sim://?rig=1", "--rise", "0.1", "--fall", "0.2", "--hold", "0",
               "--cycles", "2", "--repeats", "2", "--out", str(out), "--json"])
    assert rc == 0
    res = json.loads(capsys.readouterr().out)
    assert len(res["repeat_thrust_N"]) == 2 and len(res["cycle_thrust_N"][0]) == 2
    for f in ("rig_measurement.nc", "rig_summary.json", "rig_thrust.png"):
        assert (out / f).stat().st_size > 0
    ds = xr.open_dataset(out / "rig_measurement.nc", engine="h5netcdf")
    assert float(ds.mean_thrust) == pytest.approx(res["mean_thrust_N"])
    ds.close()
    # and a comparison figure of saved measurements (here the same one twice)
    assert main(["rig", "plot", str(out), str(out / "rig_measurement.nc"), "--labels", "a,b",
                 "--out", str(tmp_path / "cmp.png"), "--json"]) == 0
    cmp = json.loads(capsys.readouterr().out)
    assert cmp["mean_thrust_N"] == [pytest.approx(res["mean_thrust_N"])] * 2
    assert (tmp_path / "cmp.png").stat().st_size > 0


@pytest.mark.hil
def test_rig_measure_against_the_firmware_in_simavr(firmware_build, tmp_path):
    # The harness's HX711 repeats a 16-sample staircase; a tare over 16 samples takes its mean,
    # HX_BASE - HX_STEP / 2, so the net signal averages to 0 over any 16 consecutive samples.
    board = SimavrBoard(RIG_ELF, tmp_path / "pins.txt", hx711=True)
    try:
        with Device(board.url) as d:
            ds = measure(d, STROKE, cycles=2, repeats=1, tare_samples=16, rest=0.1)
    finally:
        board.close()
    n = int(ds.samples[0])
    assert abs(n - 48) <= 1                                # 80/s x 0.6 s
    # Each 0.3 s cycle holds 24 samples = 1.5 staircases: the half staircase left over (8
    # samples) is at most HX_STEP * 4 from the mean, so a cycle's mean is within
    # HX_STEP * 4 * 8 / 24 counts of 0; both cycles together (3 staircases) average to 0
    # within one sample's worth (HX_STEP * 8 / 48).
    cpn = DEFAULT_COUNTS_PER_NEWTON
    assert np.all(np.abs(ds.cycle_thrust.values) <= HX_STEP * 4 * 8 / 24 / cpn + 1e-9)
    assert abs(float(ds.mean_thrust)) <= HX_STEP * 8 / 48 / cpn + 1e-9
    assert int(ds.tare_counts[0]) == HX_BASE - HX_STEP // 2
