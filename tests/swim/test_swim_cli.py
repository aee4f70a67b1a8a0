"""``featherstar swim`` and ``featherstar plan`` as issue 5 specifies; the report section."""

import json

import numpy as np
import pytest
import xarray as xr

import featherstar.cli as cli


@pytest.fixture
def run(monkeypatch, capsys):
    monkeypatch.setattr(cli, "COMMAND_MODULES", ["featherstar.swim.cli"])

    def _run(*argv):
        rc = cli.main(list(argv))
        out, err = capsys.readouterr()
        return rc, out, err
    return _run


def test_swim_json_and_outputs(run, tmp_path):
    rc, out, _ = run("swim", "--attached", "111111,011111", "--duration", "6", "--detach", "3:2:4",
                     "--out", str(tmp_path), "--json", "--thrust-source", "robot")
    assert rc == 0
    d = json.loads(out)
    assert len(d["final_position_m"]) == 3 and d["mean_speed_m_s"] > 0
    assert isinstance(d["heading_change_deg"], float)
    assert d["events"] == [{"time_s": 3.0, "kind": "detach", "layer": 2, "slot": 4}]
    assert d["attached_end"] == "111111,011011"
    ds = xr.open_dataset(tmp_path / "trajectory.nc", engine="h5netcdf")
    assert np.allclose(ds["position"].values[-1], d["final_position_m"])
    ds.close()
    assert (tmp_path / "paths.png").stat().st_size > 1000


def test_swim_rod_resolved_layers(run):
    rc, out, _ = run("swim", "--attached", "111111,111111", "--duration", "4", "--mode", "rod",
                     "--thrust", "resolved", "--layers-on", "1", "--json")
    assert rc == 0
    d = json.loads(out)
    assert d["mode"] == "rod" and d["mean_downward_speed_m_s"] > 0
    assert d["final_position_m"][0] == 0.0 and d["final_position_m"][1] == 0.0


@pytest.mark.parametrize("argv, named", [
    (["--detach", "30:1:1"], "30.0"),                      # outside the run
    (["--attached", "111111,011111", "--detach", "1:2:1"], "already detached"),
    (["--detach", "1:3:1"], "unknown layer 3"),
    (["--layers-on", "1,5"], "unknown layer 5"),
    (["--detach", "1:2"], "'1:2'"),
    (["--detach", "1:1:7"], "unknown slot 7"),
    (["--detach", "1:1:1", "2:1:1"], "slot 1 of layer 1 is already detached at 2.0 s"),
    (["--attached", ""], "--attached: expected a non-empty value, got ''"),
    (["--duration", "0.001", "--feathers", "tables"], "0.001 s is shorter"),
    (["--duration", "0.0001"], "0.0001 s is shorter than the chains' time step"),
    (["--animate"], "--out"),
])
def test_bad_input_named(run, argv, named):
    rc, out, err = run("swim", "--duration", "5", *argv)
    assert rc == 2 and named in err and out == ""


def test_events_file(run, tmp_path):
    p = tmp_path / "ev.toml"
    p.write_text("[[event]]\ntime_s = 1.0\ndetach = [1, 2]\n[[event]]\ntime_s = 2.0\nlayer_off = 2\n")
    rc, out, _ = run("swim", "--duration", "3", "--events", str(p), "--thrust-source", "robot", "--json")
    d = json.loads(out)
    assert rc == 0 and [e["kind"] for e in d["events"]] == ["detach", "layer_off"]
    for body, named in (("time_s = 1.0\nshed = [1, 2]", "shed"), ("time_s = 1.0\ndetach = 3", "got 3"),
                        ("time_s = 1.0\ndetach = [1, 2, 3]", "[1, 2, 3]"), ("time_s = 'x'\ndetach = [1, 2]", "'x'"),
                        ("time_s = 1.0\ndetach = [1, 2]\nlayer_off = 2", "exactly one"),
                        ("time_s = 1.0\nlayer_on = 'a'", "'a'")):
        p.write_text(f"[[event]]\n{body}\n")
        rc, out, err = run("swim", "--duration", "3", "--events", str(p))
        assert rc == 2 and named in err and out == "", body


def test_plan_reaches_no_worse_and_replays(run):
    from featherstar.robot import Configuration, paper_robot
    from featherstar.swim import SwimOptions, parse_detach, swim
    from featherstar.swim.plan import point_miss

    rc, out, _ = run("plan", "--goal", "0.3,0.3,0", "--duration", "8", "--max-detach", "1", "--times", "2",
                     "--thrust-source", "robot", "--buoyancy-centre", "0,0,0", "--json")
    assert rc == 0
    d = json.loads(out)
    assert d["miss_m"] <= d["miss_without_detachment_m"]
    assert len(d["shed_at_start"]) + len(d["detach"]) <= 1
    # replay the plan independently and recompute the miss
    c = Configuration.full(paper_robot())
    if d["shed_at_start"]:
        c = c.shed(d["shed_at_start"])
    ds = swim(c, SwimOptions(duration=8, thrust_source="robot", buoyancy_centre=(0, 0, 0)),
              [parse_detach(t) for t in d["detach"]])
    assert point_miss((0.3, 0.3, 0))(ds) == pytest.approx(d["miss_m"], abs=1e-12)
    rc, _, err = run("plan", "--duration", "5")
    assert rc == 2 and "--goal" in err


def test_plan_heading_goal_improves_a_turn():
    # a symmetric robot heads +x; asking for +30 deg must shed something that turns it
    from featherstar.robot import Configuration, paper_robot, single_ring
    from featherstar.swim import SwimOptions
    from featherstar.swim.plan import heading_miss, plan

    c = Configuration.full(single_ring(paper_robot()))
    res = plan(c, heading_miss(30.0), SwimOptions(duration=10, thrust_source="robot", buoyancy_centre=(0, 0, 0)),
               max_detach=2, n_times=4)
    assert res.miss_without == pytest.approx(30.0, abs=0.5)
    assert res.miss < res.miss_without - 10             # 3.1 deg when written (two detachments)
    assert 1 <= len(res.shed_at_start) + len(res.events) <= 2


def test_swim_section_quick(tmp_path):
    from featherstar.report.swim import reproduce_section

    s = reproduce_section(tmp_path, quick=True)
    assert (tmp_path / "swim_rod_speeds.png").exists() and (tmp_path / "swim_fig10_options.png").exists()
    f = s.data["rod"]["findings"]["exact root"]
    # The optimised feathers stay faster (+29 % with the energy-consistent added mass; the source
    # reports > 60 %, shown beside it in the report, not asserted here).
    assert f["opt_over_base_c1"] > 0.1
    ring = s.data["ring"]
    assert abs(ring["111111"]["heading_change_deg"]) < 1e-6 and ring["111111"]["total_turn_deg"] < 1e-6
    assert abs(ring["110011"]["heading_change_deg"]) > 5
    # Fig. 8 bars have a spread; Fig. 9 runs are eq. 8's picks with the source's weights
    spread = s.data["rod"]["spread"]["servo on, seeded"]
    assert len(spread["draws"]) == 2
    assert all(v["std_m_s"] > 0 for k, v in spread.items() if k != "draws")
    assert sum(k.startswith("(e) [0.0, 0.0, 1.0] from") for k in ring) == 4     # 2 starts x 2 readings
    # the findings table: every row says holds or not, and a reason where not
    rows = s.data["findings"]
    assert len(rows) >= 8 and all((r["reason"] is None) == r["holds"] for r in rows)
    # the stream model is the findings' first column, and its rod runs are slower than the
    # still-water tables' (the feather's thrust falls with the speed)
    assert all(isinstance(r["stream_holds"], bool) and r["stream_result"] for r in rows)
    assert all(isinstance(r["coupled_holds"], bool) for r in rows)   # the coupled model swims free too
    assert all((r["coupled_reason"] is None) == r["coupled_holds"] and (r["coupled_holds"] or r["coupled_reason"])
               for r in rows)
    speeds = s.data["rod"]["speeds_m_s"]
    for key, v in speeds.items():
        for model in ("stream, servo on", "coupled, servo on"):
            if key.startswith(model + " |"):
                assert 0 < v < speeds[key.replace(model, "servo on", 1)]
    assert set(s.data["stream"]) == {"ring", "options"} == set(s.data["coupled"])
    for name in ("swim_fig9_detach_3d.png", "swim_fig10_options_3d.png"):
        assert (tmp_path / name).stat().st_size > 1000


def test_animation_and_speed_plot(tmp_path):
    from featherstar.robot import Configuration, paper_robot
    from featherstar.swim import Event, SwimOptions, swim
    from featherstar.swim.figures import animate, plot_speed

    ds = swim(Configuration.full(paper_robot()), SwimOptions(duration=2, thrust_source="robot"),
              [Event(1.0, "detach", 1, 1)])
    gif = animate(ds, tmp_path / "a.gif", frames=4)
    assert gif.read_bytes()[:6] in (b"GIF87a", b"GIF89a")
    png = plot_speed({"run": ds}, tmp_path / "s.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
