"""Shapes, tip angles and the rig's phase profile as observations, against data of a known truth
made by separate helpers (shape_truth: a video track of a simulated feather; profile_truth: a rig
file of one), and bad shape files refused."""

from __future__ import annotations

import json

import numpy as np
import pytest

import profile_truth
import shape_truth as st
from calibrate_helpers import simulator_csv_rows, write_csv
from featherstar.calibrate.fit import Evaluator, Objective, fit
from featherstar.calibrate.observations import layout
from featherstar.calibrate.readers import load_observations
from featherstar.cli import main
from featherstar.feather import SimulationOptions
from featherstar.stroke import Stroke

CYCLES = 4  # both sides simulate the same start-up (calibrate_helpers.CYCLES)
OPTS = SimulationOptions(cycles=CYCLES)
STROKE = Stroke(0.1, 0.5, 0.0)
TRUE_E = 1.9
#: Closed loop (noise-free, frames on the truth's own samples): issue 9's 1e-4.
CLOSED_LOOP_TOL = 1e-4
#: One noisy 2.5-cycle video (0.5 px noise at 2000 px/m, 10 % frames dropped, 5 % lost): E's
#: standard error is ~0.1 % (0.0022 GPa measured); 1 % allows the helper's own interpolation.
NOISY_TOL = 0.01


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    d = tmp_path_factory.mktemp("video")
    ds = st.video_track(40, 120, STROKE, TRUE_E, cycles=CYCLES, seed=1)
    return ds, st.write_nc(ds, d / "shape.nc")


def test_closed_loop_from_the_shape_returns_the_truth(tmp_path):
    ds = st.video_track(40, 120, STROKE, TRUE_E, cycles=CYCLES, noise_px=0, drop=0, lost=0, samples=100,
                        on_samples=True, duration_cycles=2)
    items = load_observations([st.write_nc(ds, tmp_path / "clean.nc")])
    res = fit(items, ("modulus_gpa",), options=OPTS, start=[1.5])
    assert abs(res.best[0] - TRUE_E) <= CLOSED_LOOP_TOL * TRUE_E, res.best
    assert res.cost < 1e-10 and list(res.block_summary()) == ["shape"]


def test_shape_alone_recovers_the_modulus_with_the_stroke_start_unknown(video, tmp_path, capsys):
    _, path = video
    out = tmp_path / "fit"
    assert main(["calibrate", "feather", "--data", str(path), "--fit", "modulus", "--out", str(out),
                 "--cycles", str(CYCLES), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    e, s = res["fitted"]["modulus_gpa"], res["std"]["modulus_gpa"]
    assert abs(e - TRUE_E) <= NOISY_TOL * TRUE_E, (e, s)
    assert abs(e - TRUE_E) <= 1.96 * s, (e, s)  # the 95 % interval covers the truth (seed fixed)
    shape = res["blocks"]["shape"]
    assert shape["unit"] == "m" and 0.8 < shape["rms"] < 1.25  # the tracker's 0.5 px is the noise
    (series,) = res["series"]
    # the stroke began 0.23 s into the video; the fit found it as a nuisance parameter
    assert series["stroke_start_fitted"] and series["stroke_start_s"] == pytest.approx(0.23, abs=2e-3)
    assert {"fit_shapes.png", "fit_tip_angle.png", "model.toml"} <= {p.split("/")[-1] for p in res["files"]}
    assert res["designs"] == []  # no thrust data


def test_csv_forms_give_the_shape_nc_observations(video, tmp_path):
    ds, path = video
    nc = load_observations([path])
    sigma = 0.5 / st.PX_PER_M  # what the tracker's scale gives the shape.nc
    design = {"width_mm": 40.0, "length_mm": 120.0, "rise_s": 0.1, "fall_s": 0.5, "hold_s": 0.0}
    by_s = load_observations([st.write_shape_csv(ds, tmp_path / "s.csv", sigma)], design)
    by_node = load_observations([st.write_shape_csv(ds, tmp_path / "n.csv", sigma, arc="node")], design)
    a, b, c = (layout(x) for x in (nc, by_s, by_node))
    np.testing.assert_array_equal(a.measured, b.measured)
    np.testing.assert_array_equal(a.measured, c.measured)
    np.testing.assert_allclose(a.sigma, b.sigma)
    np.testing.assert_allclose(nc[0].s_m[np.isfinite(nc[0].points[..., 0])],
                               by_s[0].s_m[np.isfinite(by_s[0].points[..., 0])])


def test_tip_angle_series_is_its_own_block(video, tmp_path):
    ds, _ = video
    tip = st.write_tip_csv(ds, tmp_path / "tip.csv", sigma_rad=0.06)
    design = {"width_mm": 40.0, "length_mm": 120.0, "rise_s": 0.1, "fall_s": 0.5, "hold_s": 0.0}
    items = load_observations([tip], design)
    obj = Objective(items)
    ev = Evaluator(items, ("modulus_gpa",), None, OPTS)
    pred = ev(np.array([[TRUE_E], [1.3]]))
    assert pred.shape == (2, obj.measured.size) and set(obj.blocks) == {"tip_angle"}
    # the truth fits the tip angles to their noise; a handbook E does not
    rms = [obj.block_summary(p)["tip_angle"]["rms"] for p in pred]
    assert rms[0] < 1.3 < rms[1], rms


def test_shape_nc_tip_angle_alone_has_its_derived_errors(video):
    # --use tip_angle on a shape.nc: the tracker's tip angle (its last two points), with the error
    # derived from the points' (sqrt 2 x 0.5 px over the last segment): RMS ~1 at the truth.
    _, path = video
    items = load_observations([path])
    obj = Objective(items, use=("tip_angle",))
    pred = Evaluator(items, ("modulus_gpa",), None, OPTS, use=("tip_angle",))(np.array([[TRUE_E]]))[0]
    summary = obj.block_summary(pred)
    assert list(summary) == ["tip_angle"] and 0.7 < summary["tip_angle"]["rms"] < 1.3, summary


def test_shape_separates_modulus_and_drag_that_thrust_cannot(tmp_path):
    # One design's mean thrust fixes E and the drag scale only together (rank-deficient); a video
    # of that design adds how it bends, which separates them. (With two designs' thrust, measured at
    # the truth: |correlation| 0.28, std E 0.064 GPa, drag 0.099; with the video 0.10, 0.0023 and 0.0078.)
    truth = {"modulus_gpa": TRUE_E, "drag_scale": 1.3}
    rows = simulator_csv_rows(truth, [(40.0, 120.0)], [STROKE], cycles=CYCLES)
    thrust = write_csv(tmp_path / "thrust.csv", rows, std_N=4e-4)
    ds = st.video_track(40, 120, STROKE, TRUE_E, cycles=CYCLES, drag_scale=1.3, noise_px=0, seed=2)
    video = st.write_nc(ds, tmp_path / "shape.nc")
    alone = fit(load_observations([thrust]), ("modulus_gpa", "drag_scale"), options=OPTS, start=[1.9, 1.3])
    assert not alone.identifiable.any() and "rank-deficient" in alone.unidentifiable_reason
    both = fit(load_observations([thrust, video]), ("modulus_gpa", "drag_scale"), options=OPTS, start=[1.9, 1.3])
    assert both.identifiable.all() and abs(both.correlation[0, 1]) < 0.5, both.correlation
    # noise-free but off the truth's samples (dropped frames, a fitted stroke start): 1e-3
    np.testing.assert_allclose(both.best, [TRUE_E, 1.3], rtol=1e-3)
    assert set(both.block_summary()) == {"thrust", "shape"}


def test_profile_block_weights_are_honest(tmp_path, capsys):
    # A rig file of the truth (3 repeats, 2 mN noise): the profile's per-bin standard errors come
    # from the samples' noise; at the fitted E the profile's weighted residuals have RMS ~1, which
    # they would not with wrong weights. With exact phase stamps the RMS is ~0.8; with the board's
    # truncated millisecond stamps it is ~1.9 (measured): on the flanks of a 0.1 s rise (~20 N/s) the
    # unknown place within the millisecond scatters a sample by ~6 mN, more than the noise, and
    # the weights do not include it (docs/calibrate.md); E stays unbiased (middle of the millisecond).
    opts = SimulationOptions(cycles=CYCLES, samples_per_cycle=400)  # pipeline.PROFILE_SAMPLES_PER_CYCLE
    for ms_stamps, rms_high in ((False, 1.4), (True, 2.5)):
        path = tmp_path / f"rig{ms_stamps}.nc"
        profile_truth.rig_file(path, modulus_gpa=TRUE_E, cycles=CYCLES, repeats=3, noise_N=2e-3, seed=5,
                               ms_stamps=ms_stamps)
        (m,) = load_observations([path])
        n_b = np.bincount(m.profile_bin, minlength=m.profile_dev_N.size)
        ratio = np.nanmedian(m.profile_sigma_N / (2e-3 / np.sqrt(n_b)))
        assert 0.85 < ratio < 1.2, ratio  # the estimated noise against the helper's 2 mN
        res = fit([m], ("modulus_gpa",), options=opts, start=[1.8], use=("thrust", "profile"))
        blocks = res.block_summary()
        # 1e-3 GPa beside the interval: the truth's own 400-sample cycle is interpolated at the samples
        assert abs(res.best[0] - TRUE_E) <= 1.96 * res.std[0] + 1e-3, (ms_stamps, res.best, res.std)
        assert 0.6 < blocks["profile"]["rms"] < rms_high, (ms_stamps, blocks)
    # the command: --use adds the profile, at 400 samples per cycle, with its figure
    out = tmp_path / "fit"
    assert main(["calibrate", "feather", "--data", str(path), "--fit", "modulus", "--out", str(out), "--cycles",
                 str(CYCLES), "--use", "thrust,profile", "--start", "1.85", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["use"] == ["thrust", "profile"] and res["blocks"]["profile"]["n"] == m.profile_dev_N.size
    assert abs(res["fitted"]["modulus_gpa"] - TRUE_E) <= 1.96 * res["std"]["modulus_gpa"] + 1e-3
    assert {"fit_profiles.png", "fit_bars.png"} <= {p.split("/")[-1] for p in res["files"]}
    assert len(res["designs"]) == 1 and res["designs"][0]["measured_N"] == pytest.approx(m.thrust_N)


@pytest.mark.parametrize("text, extra, needle", [
    ("time_s,s_m,x_m\n0,0.01,0.01\n", [], "missing columns z_m"),
    ("time_s,x_m,z_m\n0,0.01,0.01\n", [], "missing column s_m or node"),
    ("time_s,s_m,x_m,z_m,sigma_m\n" + "".join(f"{t},0.06,nan,nan,0.001\n" for t in range(6)), [], "NaN only"),
    ("time_s,s_m,x_m,z_m,sigma_m\n0.1,0.06,0.05,0.01,0.001\n0.05,0.06,0.05,0.01,0.001\n", [],
     "time 0.05 s follows 0.1 s"),
    ("time_s,s_m,x_m,z_m,sigma_m\n" + "".join(f"{t},60,55,-10,1\n" for t in range(6)), [],
     "s_m reaches 60.0 m"),
    ("time_s,s_m,x_m,z_m,sigma_m\n" + "".join(f"{t},0.06,0.05,0.01,0.001\n" for t in range(6)),
     ["--shape-design", "400,120,0.1,0.5,0"], "width_mm = 400.0 is outside the model's validity"),
    ("time_s,s_m,x_m,z_m\n" + "".join(f"{t},0.06,0.05,0.01\n" for t in range(6)), [], "give --shape-sigma-m"),
    ("time_s,tip_angle_rad,tip_angle_sigma_rad\n" + "".join(f"{t},30,0.01\n" for t in range(6)), [],
     "tip_angle_rad reaches 30.0"),
    ("time_s,s_m,x_m,z_m,sigma_m\n" + "".join(f"{t},0.06,0.05,0.01,0.001\n" for t in range(6)),
     ["--use", "thrust,wiggle"], "unknown block 'wiggle'"),
    ("time_s,s_m,x_m,z_m,sigma_m\n" + "".join(f"{t},0.06,0.05,0.01,0.001\n" for t in range(6)),
     ["--use", "thrust"], "selects no observation"),
])
def test_bad_shape_files_refused_before_anything(tmp_path, capsys, text, extra, needle):
    data = tmp_path / "bad.csv"
    data.write_text(text)
    design = [] if "--shape-design" in extra else ["--shape-design", "40,120,0.1,0.5,0"]
    out = tmp_path / "out"
    assert main(["calibrate", "feather", "--data", str(data), "--fit", "modulus", "--out", str(out),
                 *design, *extra]) == 2
    assert needle in capsys.readouterr().err
    assert not out.exists()


def test_shape_nc_without_design_or_with_another_refused(video, tmp_path, capsys):
    ds, _ = video
    bare = st.write_nc(ds, tmp_path / "bare.nc", design_attrs=False)
    out = tmp_path / "out"
    assert main(["calibrate", "feather", "--data", str(bare), "--fit", "modulus", "--out", str(out)]) == 2
    assert "records no design" in capsys.readouterr().err
    full = st.write_nc(ds, tmp_path / "full.nc")
    assert main(["calibrate", "feather", "--data", str(full), "--fit", "modulus", "--out", str(out),
                 "--shape-design", "40,140,0.1,0.5,0"]) == 2
    assert "but --shape-design says 40,140,0.1,0.5,0" in capsys.readouterr().err
    assert not out.exists()


def _coverage(seeds, tmp_path):
    covered = 0
    for seed in seeds:
        ds = st.video_track(40, 120, STROKE, TRUE_E, cycles=CYCLES, start_s=0.1 * seed, seed=100 + seed)
        res = fit(load_observations([st.write_nc(ds, tmp_path / f"v{seed}.nc")]), ("modulus_gpa",), options=OPTS)
        covered += abs(res.best[0] - TRUE_E) <= 1.96 * res.std[0]
    return covered


@pytest.mark.slow
def test_shape_interval_covers_the_truth_in_most_draws(tmp_path):
    # 10 seeded videos (each its own stroke start, noise, dropped and lost frames), E from the
    # coarse scan on: the 95 % interval covers 1.9 GPa in >= 8 (binomial: P(<= 7 | 0.95) = 1.2 %).
    assert _coverage(range(10), tmp_path) >= 8
