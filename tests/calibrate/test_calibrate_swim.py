"""``featherstar calibrate swim`` against known truths made by a separate helper (swim_truth.py:
featherstar's swim simulator with a hidden body, then what tracking does to data).

Tolerances: with 3 mm noise on ~220 frames of an 8 s side view, the fitted axial drag scale
has a standard deviation of ~0.055 (measured over seeds 1-3: 1.488, 1.510, 1.507 for a truth of
1.5), so the identification test allows 0.2 (3.6 std) and checks the 95 % interval; noise-free
data give the truth to round-off of the 0.01 s swim against the truth's 1/300 s one (1e-4).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import swim_truth as st

from featherstar.cli import main

CFG = ["--configuration", st.CONFIGURATION, "--controller", ",".join(str(v) for v in st.CONTROLLER)]


def _run(capsys, args) -> tuple[int, dict | None, str]:
    rc = main(["calibrate", "swim", *args, "--json"])
    cap = capsys.readouterr()
    return rc, (json.loads(cap.out) if rc == 0 else None), cap.err


def test_identifies_axial_drag_from_a_noisy_side_view(tmp_path, capsys):
    """1.5x the preset's axial drag, 3 mm noise, 10 % dropped frames, 30 fps, a camera clock
    started 12.3 s before... (first frame at swim time 0.7 s), a side view (no y)."""
    rng = np.random.default_rng(1)
    cols = st.tracked(st.TRUTH, start_s=0.7, record_s=8.0, clock_origin_s=12.3, rng=rng, noise_m=0.003, drop=0.1,
                      axes="xz")
    data = st.write_csv(tmp_path / "side.csv", cols)
    out = tmp_path / "cal"
    rc, res, err = _run(capsys, ["--data", str(data), "--fit", "axial_drag", *CFG, "--out", str(out)])
    assert rc == 0, err
    v, s = res["fitted"]["axial_drag"], res["std"]["axial_drag"]
    assert abs(v - 1.5) < 0.2
    assert abs(v - 1.5) < 1.96 * s          # the 95 % interval covers the truth
    assert 0.02 < s < 0.15                  # and says how well: neither zero nor uninformative
    tr = res["trajectories"][0]
    assert tr["observed_axes"] == "xz"
    assert abs(tr["start_offset_s"] - 0.7) < 0.05
    assert tr["sigma_m"]["x"] == pytest.approx(0.003, rel=0.15)  # the noise estimate
    assert 0.7 < res["reduced_chi_square"] < 1.4
    assert res["unidentifiable"] is None and res["converged"] and res["at_bounds"] == []
    # the model file: the fitted [body] vectors, the data's SHA-256, the uncertainty
    from featherstar.model import load_model
    from featherstar.model.provenance import sha256_file
    from featherstar.robot.description import load_robot

    m = load_model(out / "model.toml")
    quad, prov = m.body["quadratic_damping"]
    base = load_robot("paper").body.quadratic_damping
    assert quad[2] == pytest.approx(base[2] * v) and quad[0] == base[0]
    assert prov.source == "fitted" and prov.data[0].sha256 == sha256_file(data) and "95 %" in prov.note
    assert m.fit["std"]["axial_drag"] == pytest.approx(s)
    assert {p.rsplit("/", 1)[-1] for p in res["files"]} == {"model.toml", "fit_trajectories.png", "fit_speed.png"}
    # a rerun reads every swim from DIR/swim_evaluations and lands on the same point
    rc, again, err = _run(capsys, ["--data", str(data), "--fit", "axial_drag", *CFG, "--out", str(out)])
    assert rc == 0 and again["simulations"] == 0
    assert again["fitted"]["axial_drag"] == pytest.approx(v, rel=1e-12)


def test_closed_loop_noise_free_returns_the_truth(tmp_path, capsys):
    cols = st.tracked(st.TRUTH, start_s=0.0, record_s=6.0, clock_origin_s=3.0)
    data = st.write_csv(tmp_path / "clean.csv", cols)
    rc, res, err = _run(capsys, ["--data", str(data), "--fit", "drag", *CFG, "--out", str(tmp_path / "o"),
                                 "--no-figures"])
    assert rc == 0, err
    assert res["fitted"]["axial_drag"] == pytest.approx(1.5, abs=1e-4)
    assert abs(res["trajectories"][0]["start_offset_s"]) < 1e-4


def test_track_netcdf_top_view_with_heading_and_attributes(tmp_path, capsys):
    """A track.nc as `featherstar track swim` writes it (x, y on the plane, heading in deg, quality
    flags, NaN for lost frames) with the configuration and controller as attributes; neutral trim
    so the robot swims level, seen from above."""
    import xarray as xr

    rng = np.random.default_rng(4)
    cols = st.tracked(st.TRUTH, start_s=0.5, record_s=7.0, clock_origin_s=0.0, rng=rng, noise_m=0.002, drop=0.05,
                      axes="xy", heading_noise_rad=0.01, buoyancy_centre=(0.0, 0.0, 0.0))
    n = len(cols["time_s"])
    quality = np.where(np.isfinite(cols["x_m"]), 0, 1).astype(np.int8)
    quality[10] = 2  # a jump the linker flagged: its position must not be used
    x = cols["x_m"].copy()
    x[10] += 0.5
    ds = xr.Dataset({"x": ("time", x, {"units": "m"}), "y": ("time", cols["y_m"], {"units": "m"}),
                     "heading": ("time", np.degrees(cols["heading_rad"]) + 30.0, {"units": "deg"}),
                     "quality": ("time", quality)},
                    coords={"time": ("time", cols["time_s"], {"units": "s"})},
                    attrs={"configuration": st.CONFIGURATION, "controller": "0.1,0.5,0.0", "detector": "aruco"})
    path = tmp_path / "track.nc"
    ds.to_netcdf(path)
    rc, res, err = _run(capsys, ["--data", str(path), "--fit", "axial_drag", "--buoyancy-centre", "0,0,0",
                                 "--out", str(tmp_path / "o"), "--no-figures"])
    assert rc == 0, err
    v, s = res["fitted"]["axial_drag"], res["std"]["axial_drag"]
    assert abs(v - 1.5) < 1.96 * s and s < 0.2
    tr = res["trajectories"][0]
    assert tr["observed_axes"] == "xy" and tr["heading_samples"] > 0.9 * n
    assert tr["rms_position_error_m"] < 0.004   # the flagged jump was left out
    # the command line agreeing with the file is fine; disagreeing is refused
    rc, _, err = _run(capsys, ["--data", str(path), "--fit", "axial_drag", "--controller", "0.1,1,1",
                               "--out", str(tmp_path / "o2")])
    assert rc == 2 and "differs from the file's controller" in err and not (tmp_path / "o2").exists()


def test_added_mass_from_a_steady_segment_is_reported_unidentifiable(tmp_path, capsys):
    """Frames only from 8 s on, when the level-swimming robot is at its terminal speed: its speed
    fixes the drag, but nothing fixes the added mass (and the start offset is a translation)."""
    cols = st.tracked(st.TRUTH, start_s=8.0, record_s=3.0, clock_origin_s=1.0, axes="xy",
                      buoyancy_centre=(0.0, 0.0, 0.0))
    data = st.write_csv(tmp_path / "steady.csv", cols)
    out = tmp_path / "o"
    rc, res, err = _run(capsys, ["--data", str(data), "--fit", "axial_drag,axial_added_mass", *CFG,
                                 "--buoyancy-centre", "0,0,0", "--max-offset", "10", "--no-scan", "--out", str(out),
                                 "--no-figures"])
    assert rc == 0, err
    assert res["fitted"]["axial_added_mass"] is None and res["std"]["axial_added_mass"] is None
    assert "axial_added_mass" in res["unidentifiable"]
    assert res["fitted"]["axial_drag"] == pytest.approx(1.5, abs=1e-3)   # the speed still fixes the drag
    from featherstar.model import load_model

    m = load_model(out / "model.toml")
    assert "added_mass" not in m.body and "quadratic_damping" in m.body


def test_camera_rotated_about_the_vertical(tmp_path, capsys):
    """A top view whose axes are turned 30 deg from the swim's and shifted: --align rotation
    finds the angle and the drag."""
    rng = np.random.default_rng(7)
    cols = st.tracked(st.TRUTH, start_s=0.4, record_s=7.0, clock_origin_s=2.0, rng=rng, noise_m=0.002, drop=0.05,
                      axes="xy", buoyancy_centre=(0.0, 0.0, 0.0))
    a = np.radians(30.0)
    x, y = cols["x_m"], cols["y_m"]
    cols["x_m"], cols["y_m"] = np.cos(a) * x - np.sin(a) * y + 0.3, np.sin(a) * x + np.cos(a) * y - 0.1
    data = st.write_csv(tmp_path / "turned.csv", cols)
    rc, res, err = _run(capsys, ["--data", str(data), "--fit", "axial_drag", *CFG, "--buoyancy-centre", "0,0,0",
                                 "--align", "rotation", "--out", str(tmp_path / "o"), "--no-figures"])
    assert rc == 0, err
    v, s = res["fitted"]["axial_drag"], res["std"]["axial_drag"]
    assert abs(v - 1.5) < 1.96 * s and s < 0.2
    assert res["trajectories"][0]["camera_rotation_deg"] == pytest.approx(30.0, abs=1.0)


HEAD = "time_s,x_m,y_m,z_m"


@pytest.mark.parametrize("text, extra, needle", [
    ("time_s,heading_rad\n0,0\n1,0", [], "missing position columns"),
    ("x_m,y_m\n0,0\n1,0", [], "missing column time_s"),
    (HEAD + "\n" + "\n".join(f"{i * 0.1},,," for i in range(20)), [], "every position is NaN"),
    (HEAD + "\n" + "\n".join(f"{0.1 * (i if i != 5 else 3)},{i},0,0" for i in range(20)), [],
     "times must increase, got 0.4 s then 0.30000000000000004 s"),
    (HEAD + "\n" + "\n".join(f"{i * 0.1},{i * 10},0,0" for i in range(20)), [], "a file in mm?"),
    (HEAD + "\n" + "\n".join(f"{i * 0.1},{i * 0.01},0,0" for i in range(20)), ["--configuration", "11111,111111"],
     "has 5 characters"),
    (HEAD + "\n" + "\n".join(f"{i * 0.1},{i * 0.01},0,0" for i in range(20)), ["--fit", "body_drag"],
     "unknown parameter 'body_drag'"),
    (HEAD + "\n" + "\n".join(f"{i * 0.1},{i * 0.01},0,0" for i in range(20)), ["--controller", "0.1,0.5"],
     "controller must be RISE,FALL,HOLD in s, got '0.1,0.5'"),
    (HEAD + "\n0,0,0,0\n0.1,0.001,0,0", [], "2 tracked samples, need at least 8"),
])
def test_bad_input_refused_exit_2_nothing_written(tmp_path, capsys, text, extra, needle):
    data = tmp_path / "bad.csv"
    data.write_text(text + "\n")
    out = tmp_path / "out"
    args = ["calibrate", "swim", "--data", str(data), "--fit", "axial_drag", "--configuration", st.CONFIGURATION,
            "--controller", "0.1,0.5,0", "--out", str(out)]
    for i in range(0, len(extra), 2):  # replace a flag's value
        args[args.index(extra[i]) + 1] = extra[i + 1]
    assert main(args) == 2
    assert needle in capsys.readouterr().err
    assert not out.exists()


def test_missing_configuration_and_controller_are_asked_for(tmp_path, capsys):
    data = tmp_path / "d.csv"
    data.write_text(HEAD + "\n" + "\n".join(f"{i * 0.1},{i * 0.01},0,0" for i in range(20)) + "\n")
    assert main(["calibrate", "swim", "--data", str(data), "--fit", "axial_drag", "--out", str(tmp_path / "o")]) == 2
    assert "needs its configuration" in capsys.readouterr().err
    assert main(["calibrate", "swim", "--data", str(data), str(data), "--fit", "axial_drag", "--configuration",
                 "111111,111111", "111111,111111", "111111,111111", "--controller", "0.1,0.5,0",
                 "--out", str(tmp_path / "o")]) == 2
    assert "one value for all data files or one per file (2), got 3" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_two_files_drag_and_added_mass_coverage(tmp_path, capsys):
    """Drag and added mass together from two swims from rest (full 3-D tracking, 3 mm noise, 10 %
    dropped frames, unknown start offsets), over 6 seeds: each 95 % interval covers the truth in
    at least 5 draws."""
    truth = {"axial_drag": 1.5, "axial_added_mass": 2.0}
    covered = {"axial_drag": 0, "axial_added_mass": 0}
    seeds = range(6)
    for seed in seeds:
        rng = np.random.default_rng(100 + seed)
        files = []
        for k, (start, origin) in enumerate(((0.3, 5.0), (0.1, 0.0))):
            cols = st.tracked(truth, start_s=start, record_s=8.0, clock_origin_s=origin, rng=rng, noise_m=0.003,
                              drop=0.1)
            files.append(str(st.write_csv(tmp_path / f"s{seed}_{k}.csv", cols)))
        rc, res, err = _run(capsys, ["--data", *files, "--fit", "axial_drag,axial_added_mass", *CFG,
                                     "--out", str(tmp_path / f"o{seed}"), "--no-figures"])
        assert rc == 0, err
        for n in covered:
            covered[n] += abs(res["fitted"][n] - truth[n]) < 1.96 * res["std"][n]
    assert all(c >= len(seeds) - 1 for c in covered.values()), covered


def test_rod_drag_fitted_under_the_coupled_model(tmp_path, capsys):
    """A rod swim of the coupled model (flexible chains riding the body) with 1.5x the preset's
    axial drag, seen from the side with 2 mm noise: ``--feathers flexible`` fits the drag back,
    and the still-water tables, fitted to the same record, land elsewhere (they swim faster for
    the same drag)."""
    # The record starts with the stroke (at rest, on a clock of its own): on the rod the speed is
    # nearly constant, so a record that starts mid-swim lets the start offset trade with the drag
    # (offset 1.7 s for 0.5 s, drag 1.20, when written).
    rng = np.random.default_rng(4)
    cols = st.tracked(st.TRUTH, start_s=0.0, record_s=8.0, clock_origin_s=1.0, rng=rng, noise_m=0.002, axes="xz",
                      mode="rod", feathers="flexible")
    data = st.write_csv(tmp_path / "rod.csv", cols)
    args = ["--data", str(data), "--fit", "axial_drag", *CFG, "--mode", "rod", "--start", "down", "--no-figures"]
    rc, res, err = _run(capsys, args + ["--feathers", "flexible", "--out", str(tmp_path / "c")])
    assert rc == 0, err
    v, s = res["fitted"]["axial_drag"], res["std"]["axial_drag"]
    assert abs(v - 1.5) < 1.96 * s and s < 0.2               # 1.433 +- 0.048 when written
    # the still-water tables swim the ring far faster for the same drag: fitted to this record
    # they need the drag at the fit's upper bound (20x)
    rc, tables, err = _run(capsys, args + ["--out", str(tmp_path / "t")])
    assert rc == 0, err
    assert tables["fitted"]["axial_drag"] > 1.5 + 10 * s
