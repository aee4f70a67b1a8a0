"""The console's host-side state machine against the sim:// twin: checks before the board,
ARM -> FIRE with the confirmation, control, emergency stop, the watchdog after a page leaves,
reconnecting after a reset, and the session record."""

from __future__ import annotations

import itertools
import time

import pytest
from console_helpers import feed, wait_for

from featherstar.console.recorder import read_session
from featherstar.device.config import SafetyConfig


def _stroke(layer=1, **kw):
    return {"type": "set_stroke", "layer": layer, "rise_s": 0.1, "fall_s": 0.5, "hold_s": 0.0, **kw}


@pytest.mark.parametrize("msg, reason", [
    (_stroke(amplitude_deg=41), "stroke amplitude must be in [0, 40] deg, got 41"),
    (_stroke(rise_s=0), "stroke rise time must be in"),
    (_stroke(rise_s="0.1"), "stroke rise time must be a number"),
    (_stroke(hold_s=30.0), "period rise + fall + 2 hold must be <= 60 s"),
    (_stroke(layer=3), "layer must be in 1..2, got 3"),
    (_stroke(layer=True), "layer must be an integer"),
    (_stroke(shape="square"), "stroke shape must be one of"),
    (_stroke(direction=2), "stroke direction must be +1 or -1"),
    (_stroke(speed=3), "unknown stroke field 'speed'"),
    ({"type": "set_stroke", "layer": 1, "preset": 4}, "controller preset must be in 1..3"),
    ({"type": "arm", "layer": 1, "slot": 7}, "slot must be in 1..6, got 7"),
    ({"type": "arm", "layer": 0, "slot": 1}, "layer must be in 1..2, got 0"),
    ({"type": "fire", "layer": 2, "slot": 4, "confirm_code": "x"}, "not armed: ARM 2:4 first"),
    ({"type": "fire", "layer": 2, "slot": 4}, "FIRE needs the page's confirmation"),
    ({"type": "fire", "layer": 1, "slot": 1, "confirm_code": "x", "pulse_ms": 501},
     "detach pulse (ms) must be in 1..500"),
    ({"type": "start", "layers": []}, "layers must be a non-empty list"),
    ({"type": "start", "layers": [1]}, "layer 1 has no stroke on the board"),
    ({"type": "self_destruct"}, "unknown command 'self_destruct'"),
    ("hello", "must be a JSON object"),
])
def test_bad_input_is_refused_with_its_reason_and_nothing_is_sent(make_session, msg, reason):
    s = make_session()
    s.connect("p")
    r = s.command("p", msg)
    assert r["ok"] is False and r["by"] == "host"
    assert reason in r["error"]
    assert s.device.actions() == ["HELLO", "SET_SAFETY"]  # only the set-up at open
    assert any(e["kind"] == "refused" and reason in e["text"] for e in s.log_since(0))


def test_arm_fire_detaches_and_a_second_fire_is_refused_by_the_board_in_words(make_session):
    s = make_session()
    s.connect("p")
    r = s.command("p", {"type": "arm", "layer": 2, "slot": 4})
    assert r["ok"] and r["window_ms"] == 2000
    assert s.snapshot("p")["slots"][1][3]["state"] == "armed"
    assert "token" not in str(s.snapshot("p"))  # the board's token stays on the host
    f = s.command("p", {"type": "fire", "layer": 2, "slot": 4, "confirm_code": r["confirm_code"]})
    assert f == {"ok": True, "layer": 2, "slot": 4, "pulse_ms": 200}
    assert s.snapshot("p")["slots"][1][3]["state"] == "detached"
    # the same FIRE replayed: the arming is used up (host), nothing sent
    n = len(s.device.actions())
    again = s.command("p", {"type": "fire", "layer": 2, "slot": 4, "confirm_code": r["confirm_code"]})
    assert not again["ok"] and "not armed" in again["error"] and len(s.device.actions()) == n
    # ARM of the detached slot: the board refuses, and the page gets its reason in words
    a = s.command("p", {"type": "arm", "layer": 2, "slot": 4})
    assert a == {"ok": False, "error": "slot already detached", "by": "board", "status": "STATE"}


def test_a_page_puts_a_shed_feather_back_and_the_slot_can_be_armed_again(make_session):
    s = make_session()
    s.connect("p")
    s.connect("q")                                             # a viewer
    r = s.command("p", {"type": "arm", "layer": 1, "slot": 5})
    assert s.command("p", {"type": "fire", "layer": 1, "slot": 5, "confirm_code": r["confirm_code"]})["ok"]
    assert s.snapshot("p")["slots"][0][4]["state"] == "detached"
    assert "read-only" in s.command("q", {"type": "refit", "layer": 1, "slot": 5})["error"]
    assert "slot must be" in s.command("p", {"type": "refit", "layer": 1, "slot": 9})["error"]
    busy = s.command("p", {"type": "refit", "layer": 1, "slot": 5})   # the board waits out its cool-down
    assert busy["status"] == "BUSY" and "cool-down" in busy["error"]
    wait_for(lambda: s.status is not None and not s.status.cooling and not s.status.solenoid_on, timeout=10.0)
    back = s.command("p", {"type": "refit", "layer": 1, "slot": 5})
    assert back == {"ok": True, "layer": 1, "slot": 5, "detached": []}
    assert s.device.actions()[-1] == "REFIT"
    assert s.snapshot("p")["slots"][0][4]["state"] == "attached"
    assert s.command("p", {"type": "arm", "layer": 1, "slot": 5})["ok"]


def test_fire_during_the_cool_down_is_busy(make_session):
    s = make_session()
    s.connect("p")
    s.detach("p", 1, 1)
    r = s.command("p", {"type": "arm", "layer": 1, "slot": 2})
    if not r["ok"]:  # still inside the 200 ms pulse: the board refuses ARM as busy
        assert r["error"].startswith("busy")
        return
    f = s.command("p", {"type": "fire", "layer": 1, "slot": 2, "confirm_code": r["confirm_code"]})
    assert f["ok"] is False and f["by"] == "board" and f["error"].startswith("busy")


def test_confirmation_is_per_arming_and_per_page_and_the_window_is_kept(make_session):
    s = make_session(safety=SafetyConfig(watchdog_ms=300, arm_window_ms=150))
    s.connect("p")
    s.connect("q")
    r = s.command("p", {"type": "arm", "layer": 1, "slot": 3})
    bad = s.command("p", {"type": "fire", "layer": 1, "slot": 3, "confirm_code": "0" * 16})
    assert not bad["ok"] and "confirmation does not match" in bad["error"]
    r = s.command("p", {"type": "arm", "layer": 1, "slot": 3})
    assert s.command("q", {"type": "fire", "layer": 1, "slot": 3, "confirm_code": r["confirm_code"]})["error"] \
        == "this page is read-only: take control first"
    time.sleep(0.25)
    late = s.command("p", {"type": "fire", "layer": 1, "slot": 3, "confirm_code": r["confirm_code"]})
    assert not late["ok"] and "window" in late["error"]
    assert "FIRE" not in s.device.actions()
    assert s.snapshot()["slots"][0][2]["state"] == "attached"


def test_second_page_is_read_only_until_it_takes_control(make_session):
    s = make_session()
    assert s.connect("a") == "controller"
    assert s.connect("b") == "viewer"
    r = s.command("b", _stroke())
    assert r == {"ok": False, "error": "this page is read-only: take control first", "by": "host"}
    assert s.command("b", {"type": "take_control"})["ok"]
    assert s.role("a") == "viewer" and s.role("b") == "controller"
    assert s.command("b", _stroke())["ok"]
    assert s.command("a", {"type": "start", "layers": [1]})["ok"] is False


def test_emergency_stop_from_any_page_stops_and_locks(make_session):
    s = make_session()
    s.connect("a")
    s.connect("b")
    assert s.command("a", _stroke(1))["ok"] and s.command("a", _stroke(2))["ok"]
    assert s.command("a", {"type": "start", "layers": [1, 2]})["ok"]
    s.command("a", {"type": "arm", "layer": 1, "slot": 5})
    assert s.status.running_layers == (1, 2)
    r = s.command("b", {"type": "estop"})  # a read-only page may stop the robot
    assert r["ok"] and s.status.running is False
    snap = s.snapshot("a")
    assert snap["estop"] and snap["armed"] is None and not any(l["running"] for l in snap["layers"])
    # neutral (centre + trim) from the next servo frame on
    wait_for(lambda: all(l["pulse_us"] == 1500 for l in s.snapshot()["layers"]), timeout=0.5)
    for msg in ({"type": "start", "layers": [1]}, {"type": "arm", "layer": 1, "slot": 5}):
        assert "emergency stop is engaged" in s.command("a", msg)["error"]
    assert s.command("a", {"type": "clear_estop"})["ok"]
    assert s.command("a", {"type": "start", "layers": [1]})["ok"]


def test_the_emergency_stop_reaches_the_board_while_another_command_holds_the_link(make_session):
    """A transaction holding the link (a FIRE being retried, a tare, a mission's command) must not
    hold the ESTOP back: the button writes one ESTOP frame to the port at once, and the board (the
    twin here) is latched before the link is free again; a CLEAR while the stop is pressed again
    does not unlock the console."""
    import threading

    s = make_session()
    s.connect("a")
    assert s.command("a", _stroke(1))["ok"] and s.command("a", _stroke(2))["ok"]
    assert s.command("a", {"type": "start", "layers": [1]})["ok"]
    board = s.device._port.board
    held, release = threading.Event(), threading.Event()

    def hold_the_link():
        with s.commands.link_loop.io:
            held.set()
            release.wait(5.0)

    holder = threading.Thread(target=hold_the_link)
    holder.start()
    assert held.wait(5.0)
    done = []
    presser = threading.Thread(target=lambda: done.append(s.command("a", {"type": "estop"})))
    presser.start()
    wait_for(lambda: board.estop, timeout=2.0)   # latched while the link is still held
    assert not done and board.running_mask == 0
    release.set()
    holder.join(5.0)
    presser.join(5.0)
    assert done and done[0]["ok"] and s.snapshot("a")["estop"]
    assert s.command("a", {"type": "clear_estop"})["ok"] and not board.estop


def test_stopping_one_layer_keeps_the_other_running(make_session):
    s = make_session()
    s.connect("a")
    s.command("a", _stroke(1))
    s.command("a", _stroke(2))
    s.command("a", {"type": "start", "layers": [1]})
    assert s.command("a", {"type": "start", "layers": [2]})["running"] == [1, 2]
    assert s.command("a", {"type": "stop", "layers": [1]})["running"] == [2]
    assert s.status.running_layers == (2,)
    assert s.command("a", {"type": "stop"})["running"] == []
    assert not s.status.running


def test_watchdog_stops_the_stroke_after_the_controlling_page_leaves(make_session):
    s = make_session()  # board watchdog 300 ms
    s.connect("a")
    s.command("a", _stroke())
    s.command("a", {"type": "start", "layers": [1]})
    feed(s, "a", 0.8)  # heartbeats keep it running past the watchdog period
    assert s.status.running and s.status.layers[0].cycle >= 1
    s.disconnect("a")
    took = wait_for(lambda: s.status is not None and not s.status.running, timeout=3.0)
    # 300 ms of silence trips the board; the host sees the WATCHDOG event at its next 50 ms look
    # (one poll interval), so within 300 + 50 ms plus the poll in flight (tolerance 150 ms)
    assert 0.25 < took < 0.45, took
    assert s.status.watchdog_tripped and s.watchdog_events == 1
    assert any("WATCHDOG" in e["text"] for e in s.log_since(0))


def test_a_page_whose_heartbeats_stop_lets_the_watchdog_stop_the_stroke(make_session):
    s = make_session(page_timeout=0.3)
    s.connect("a")
    s.command("a", _stroke())
    s.command("a", {"type": "start", "layers": [1]})
    feed(s, "a", 0.5)
    assert s.status.running
    took = wait_for(lambda: not s.status.running, timeout=3.0)  # page still connected, silent
    assert took < 0.3 + 0.3 + 0.2, took  # page timeout + board watchdog + polls
    assert s.snapshot("a")["link"]["watchdog_tripped"]


def test_reconnect_after_the_board_resets(make_session):
    s = make_session()
    s.connect("a")
    s.command("a", _stroke())
    s.device.port.close()  # the link drops (a real Uno resets when its port is reopened)
    wait_for(lambda: s.resets >= 1, timeout=5.0)
    snap = s.snapshot("a")
    assert snap["link"]["state"] == "connected" and snap["link"]["firmware"] == "1.1.0"
    assert snap["layers"][0]["stroke"]["on_board"] is False  # the page is told to set it again
    assert "no stroke on the board" in s.command("a", {"type": "start", "layers": [1]})["error"]
    assert s.command("a", _stroke())["ok"] and s.command("a", {"type": "start", "layers": [1]})["ok"]


def test_rig_samples_reach_the_plot_and_the_cycle_mean(make_session):
    # the twin's load cell runs the feather simulator for a new stroke (seconds, the first
    # time) on the board's wall clock: a long watchdog so that does not trip it
    s = make_session("sim://?rig=1", safety=SafetyConfig(watchdog_ms=5000))
    s.connect("a")
    s.command("a", _stroke())
    s.command("a", {"type": "start", "layers": [1]})
    end = time.monotonic() + 15.0
    while s.cycle_mean_N is None and time.monotonic() < end:  # a cycle of 0.6 s, after the set-up
        feed(s, "a", 0.2)
    samples = s.samples_since(0)
    gaps = {round(b[1] - a[1], 4) for a, b in itertools.pairwise(samples)}
    assert len(samples) > 40 and gaps == {0.0125}  # 80 per second, none dropped
    assert s.cycle_mean_N is not None and s.cycle_mean_of >= 0  # cycle 0 is the first whole one
    # the twin's load cell reads the feather simulator's thrust for p* (~10 mN, noise 2 mN)
    assert 0.0 < s.cycle_mean_N < 0.05


def test_session_file_records_commands_replies_events_and_status(make_session, tmp_path):
    s = make_session()
    s.connect("a")
    s.command("a", _stroke())
    s.command("a", _stroke(amplitude_deg=99))
    r = s.command("a", {"type": "arm", "layer": 1, "slot": 2})
    s.command("a", {"type": "fire", "layer": 1, "slot": 2, "confirm_code": r["confirm_code"]})
    time.sleep(0.4)  # the pulse ends: PULSE_DONE
    s.close()
    recs = read_session(tmp_path / "session-0.jsonl")
    kinds = {r["kind"] for r in recs}
    assert {"session", "command", "reply", "refused", "event", "status", "end"} <= kinds
    assert recs[0]["schema"] == "featherstar-console-session" and recs[-1]["kind"] == "end"
    assert all(b["t"] >= a["t"] - 1e-3 for a, b in itertools.pairwise(recs))  # host time, in order
    fire = [r for r in recs if r["kind"] == "command" and r["text"].startswith("FIRE")]
    assert fire and fire[0]["layer"] == 1 and fire[0]["slot"] == 2
    assert all(r.get("command", {}).get("confirm_code") in (None, "***")
               for r in recs if isinstance(r.get("command"), dict))
    assert any(r["kind"] == "event" and r["event"] == "PULSE_DONE" for r in recs)


def test_read_session_drops_a_cut_last_line_and_refuses_other_files(tmp_path):
    from featherstar.console.recorder import Recorder

    rec = Recorder(tmp_path / "a.jsonl")
    rec.write("link", text="x")
    rec.close()
    p = tmp_path / "a.jsonl"
    p.write_text(p.read_text() + '{"t": 1, "kind": "sta')
    assert [r["kind"] for r in read_session(p)] == ["session", "link", "end"]
    other = tmp_path / "b.jsonl"
    other.write_text('{"t": 1, "kind": "status"}\n')
    with pytest.raises(ValueError, match="not a featherstar console session file"):
        read_session(other)
    with pytest.raises(ValueError, match="already exists"):
        Recorder(p)
