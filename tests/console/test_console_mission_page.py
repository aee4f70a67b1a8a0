"""Missions from the console page on the sim:// twin: load (the events TOML as text), preview (the
``--dry-run`` predicted path), run with pause / resume / abort, refusals with a reason and nothing
sent; at the session level and over the websocket (Starlette's TestClient)."""

from __future__ import annotations

import time

import pytest
from console_helpers import wait_for

from featherstar.console.mission import MissionAborted, events_from_record
from featherstar.console.mission_run import MissionControl
from featherstar.console.recorder import read_session

#: One servo frame [s]: the board applies a command at its next frame (the mission's timing bound).
FRAME_S = 0.020
#: How late a pause or an abort may stop the layers [s]: the mission thread wakes on the request at
#: once; one STOP exchange with the twin and a STATUS poll take a few ms; 0.1 s leaves room for a
#: loaded CI machine while still telling "at the request" from "at the next event".
REACT_S = 0.1

EVENTS = """
[[event]]
time_s = 0.3
detach = [2, 4]

[[event]]
time_s = 0.8
layer_off = 1
"""


def _load(s, client, **kw):
    msg = {"toml": EVENTS, "name": "plan.toml", "stroke": {"rise_s": 0.1, "fall_s": 0.5, "hold_s": 0.0},
           "duration_s": 1.2, **kw}
    return s.command(client, {"type": "mission_load", **msg})


def test_load_run_pause_resume_keeps_mission_times(make_session, tmp_path):
    s = make_session()
    c = "page"
    assert s.connect(c) == "controller"
    r = _load(s, c)
    assert r["ok"], r
    snap = s.snapshot(c)["mission"]
    assert snap["state"] == "loaded" and snap["name"] == "plan.toml" and snap["duration_s"] == 1.2
    assert [(e["kind"], e["layer"], e["slot"]) for e in snap["planned"]] == [("detach", 2, 4), ("layer_off", 1, 0)]
    assert s.command(c, {"type": "mission_run"})["ok"]
    wait_for(lambda: len(s.missions.executed) == 1, timeout=3)
    assert s.command(c, {"type": "mission_pause"})["ok"]
    t_pause = time.monotonic()
    wait_for(lambda: s.snapshot(c)["mission"]["state"] == "paused", timeout=REACT_S * 5)
    wait_for(lambda: s.status is not None and not s.status.running, timeout=REACT_S)
    paused_at = s.snapshot(c)["mission"]["elapsed_s"]
    time.sleep(0.6)  # longer than the wait to the next event (0.8 s): it must not come while paused
    assert len(s.missions.executed) == 1
    assert s.snapshot(c)["mission"]["elapsed_s"] == pytest.approx(paused_at, abs=1e-9)  # the clock stands still
    assert s.command(c, {"type": "mission_resume"})["ok"]
    wait_for(lambda: s.status is not None and set(s.status.running_layers) == {1, 2}, timeout=REACT_S * 5)
    wait_for(lambda: s.snapshot(c)["mission"]["state"] == "done", timeout=3)
    assert time.monotonic() - t_pause > 0.6 + 0.8 - 0.3 - 0.1  # the pause added its length to the run
    m = s.snapshot(c)["mission"]
    assert m["stopped"] == "end" and not s.status.running
    late = [e["executed_s"] - e["time_s"] for e in m["executed"]]
    assert all(0 <= x < FRAME_S for x in late), late  # mission times, pauses left out
    assert [e["reply"] for e in m["executed"]] == ["OK", "OK"]
    s.close()
    recs = read_session(s.recorder.path)
    phases = [r["phase"] for r in recs if r["kind"] == "mission"]
    assert phases == ["start", "event", "pause", "resume", "event", "end"]
    assert events_from_record(s.recorder.path) == m["executed"]


def test_abort_and_emergency_stop_end_the_mission(make_session):
    s = make_session()
    c = "page"
    assert s.connect(c) == "controller"
    assert _load(s, c, duration_s=5.0)["ok"]
    assert s.command(c, {"type": "mission_run"})["ok"]
    wait_for(lambda: len(s.missions.executed) == 1, timeout=2)  # 2:4 shed at 0.3 s
    assert s.command(c, {"type": "mission_abort"})["ok"]
    took = wait_for(lambda: s.snapshot(c)["mission"]["state"] == "done", timeout=2)
    assert took < REACT_S * 5 and not s.status.running
    m = s.snapshot(c)["mission"]
    assert m["stopped"] == "aborted" and m["abort_reason"] == "aborted by page page" and len(m["executed"]) == 1
    # run it again (same plan; 2:4 now detached by the board, so the load's check refuses it)
    r = _load(s, c)
    assert not r["ok"] and "2:4 is already detached (by the board)" in r["error"]
    assert _load(s, c, toml=EVENTS.replace("[2, 4]", "[2, 5]"), duration_s=5.0)["ok"]
    assert s.command(c, {"type": "mission_run"})["ok"]
    wait_for(lambda: s.status is not None and s.status.running, timeout=2)
    assert s.command(c, {"type": "estop"})["ok"]
    wait_for(lambda: s.snapshot(c)["mission"]["state"] == "done", timeout=2)
    m = s.snapshot(c)["mission"]
    assert m["stopped"] == "aborted" and m["abort_reason"] == "emergency stop" and not s.status.running
    r = s.command(c, {"type": "mission_run"})
    assert not r["ok"] and "emergency stop is engaged" in r["error"]


def test_the_controlling_page_leaving_aborts_its_mission(make_session):
    s = make_session()
    c = "page"
    assert s.connect(c) == "controller"
    assert _load(s, c, duration_s=5.0)["ok"]
    assert s.command(c, {"type": "mission_run"})["ok"]
    wait_for(lambda: s.status is not None and s.status.running, timeout=2)
    s.disconnect(c)
    wait_for(lambda: s.missions.snapshot()["state"] == "done", timeout=2)
    assert s.missions.snapshot()["abort_reason"] == "the controlling page page left" and not s.status.running


@pytest.mark.parametrize(("fields", "needle"), [
    ({"toml": EVENTS.replace("0.8", "0.2")}, "out of order"),
    ({"toml": EVENTS + "\n[[event]]\ntime_s = 0.9\ndetach = [2, 4]\n"}, "2:4 is already detached earlier"),
    ({"toml": EVENTS.replace("[2, 4]", "[2, 7]")}, "slot must be 1..6"),
    ({"toml": "[[event]\n"}, "plan.toml"),
    ({"toml": 5}, "mission toml must be the events file's text"),
    ({"duration_s": "1"}, "mission duration must be a number"),
    ({"stroke": {"rise_s": 0.1, "fall_s": 0.5, "hold_s": 0.0, "amplitude_deg": 75}}, "stroke amplitude"),
    ({"layers_on": [3]}, "layer must be in 1..2"),
])
def test_bad_missions_are_refused_naming_why_and_nothing_is_sent(make_session, fields, needle):
    s = make_session()
    c = "page"
    assert s.connect(c) == "controller"
    r = _load(s, c, **fields)
    assert not r["ok"] and r["by"] == "host" and needle in r["error"], r
    assert s.device.actions() == ["HELLO", "SET_SAFETY"]
    assert s.snapshot(c)["mission"]["state"] == "none"


def test_mission_commands_need_control_and_a_loaded_mission(make_session):
    s = make_session()
    a, b = "a", "b"
    assert (s.connect(a), s.connect(b)) == ("controller", "viewer")
    for kind in ("mission_run", "mission_preview"):
        assert s.command(a, {"type": kind})["error"] == "no mission loaded: load an events file first"
    for kind in ("mission_pause", "mission_resume", "mission_abort"):
        assert s.command(a, {"type": kind})["error"] == "no mission is running"
    assert s.command(b, {"type": "mission_load", "toml": EVENTS})["error"] == \
        "this page is read-only: take control first"
    assert s.device.actions() == ["HELLO", "SET_SAFETY"]


@pytest.mark.parametrize("feathers", [None, "flexible"])
def test_preview_is_the_dry_run_path(make_session, tmp_path, feathers):
    """The page's preview equals ``predict`` of the same mission (what ``--dry-run`` prints), on
    the tables by default or with the coupled model."""
    from featherstar.console.mission import predict

    s = make_session()
    c = "page"
    assert s.connect(c) == "controller"
    assert _load(s, c, duration_s=2.0)["ok"]
    assert s.command(c, {"type": "mission_preview", **({"feathers": feathers} if feathers else {})})["ok"]
    wait_for(lambda: s.snapshot(c)["mission"]["preview"]["state"] != "running", timeout=120)
    p = s.snapshot(c)["mission"]["preview"]
    assert p["state"] == "done", p["error"]
    ref = predict(s.missions.mission, feathers=feathers or "tables")
    assert p["summary"]["feathers"] == (feathers or "tables")
    assert p["path_t_xyz_m"] == ref["path_t_xyz_m"] and p["path_t_xyz_m"][0][0] == 0.0
    assert s.device.actions() == ["HELLO", "SET_SAFETY"]  # a preview sends nothing


def test_preview_refuses_an_unknown_feather_model(make_session):
    s = make_session()
    c = "page"
    assert s.connect(c) == "controller"
    assert _load(s, c, duration_s=2.0)["ok"]
    r = s.command(c, {"type": "mission_preview", "feathers": "rigid"})
    assert not r["ok"] and "must be 'tables' or 'flexible', got 'rigid'" in r["error"]


def test_mission_control_clock_stands_still_while_paused():
    now = [10.0]
    ctl = MissionControl(clock=lambda: now[0])
    ctl.t0 = ctl.clock()
    now[0] = 11.0
    assert ctl.elapsed() == 1.0
    ctl.abort("x")
    with pytest.raises(MissionAborted, match="x"):
        ctl.checkpoint(None)


def test_websocket_load_run_abort(make_session):
    from starlette.testclient import TestClient

    from featherstar.console import server as srv

    s = make_session()
    with TestClient(srv.create_app(s)) as cl, cl.websocket_connect("/ws") as ws:
        assert ws.receive_json()["role"] == "controller"

        def reply():
            for _ in range(400):
                m = ws.receive_json()
                if m["type"] == "reply":
                    return m
            raise AssertionError("no reply")

        def mission_state():
            for _ in range(400):
                m = ws.receive_json()
                if m["type"] == "state":
                    return m["mission"]
            raise AssertionError("no state")

        ws.send_json({"type": "mission_load", "id": 1, "toml": EVENTS, "name": "../../etc/plan.toml",
                      "stroke": {"preset": 1}, "duration_s": 5.0})
        r = reply()
        assert r["ok"] and r["command"] == "mission_load" and r["mission"]["name"] == "plan.toml"
        ws.send_json({"type": "mission_run", "id": 2})
        assert reply()["ok"]
        for _ in range(100):
            m = mission_state()
            if m["executed"]:
                break
        assert m["state"] == "running" and m["executed"][0]["kind"] == "detach" and m["elapsed_s"] > 0.3
        ws.send_json({"type": "mission_abort", "id": 3})
        assert reply()["ok"]
        for _ in range(100):
            m = mission_state()
            if m["state"] == "done":
                break
        assert m["stopped"] == "aborted"
        ws.send_json({"type": "mission_load", "id": 4, "toml": EVENTS.replace("0.8", "0.1")})
        r = reply()
        assert not r["ok"] and "out of order" in r["error"]
