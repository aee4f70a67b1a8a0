"""Missions on the sim:// twin: events at their times (within one servo frame), the session file
replays into the same event list, bad files refused before anything is sent, the CLI."""

from __future__ import annotations

import itertools
import json
import re
import subprocess
import sys

import pytest
from console_helpers import SOLENOID_1_3, SOLENOID_2_4, us
from device_boards import CHAR_CYCLES

from featherstar.console import commands as C
from featherstar.console.mission import (
    check_events,
    events_from_record,
    load_mission,
    run_mission,
)
from featherstar.device import protocol as P
from featherstar.stroke import Stroke

#: One servo frame [s]: the board applies a command at its next frame.
FRAME_S = 0.020

#: The second detach comes after the first one's pulse (200 ms) and cool-down (1 s).
EVENTS = """
[[event]]
time_s = 0.3
detach = [2, 4]

[[event]]
time_s = 0.6
layer_off = 1

[[event]]
time_s = 0.9
layer_on = 1

[[event]]
time_s = 1.7
detach = [1, 3]
"""


def _stroke():
    return C.StrokeRequest(Stroke.from_deg(0.1, 0.5, 0.0))


def test_mission_runs_events_at_their_times_and_replays_from_the_record(make_session, tmp_path):
    f = tmp_path / "m.toml"
    f.write_text(EVENTS)
    m = load_mission(f, _stroke(), duration=2.0)
    s = make_session()
    res = run_mission(s, m)
    assert res["stopped"] == "end" and not s.status.running
    assert [(e["kind"], e["layer"], e["slot"], e["reply"]) for e in res["events"]] == [
        ("detach", 2, 4, "OK"), ("layer_off", 1, 0, "OK"), ("layer_on", 1, 0, "OK"), ("detach", 1, 3, "OK")]
    late = [e["executed_s"] - e["time_s"] for e in res["events"]]
    print("mission event lateness [ms]:", [round(x * 1000, 1) for x in late])
    assert all(0 <= x < FRAME_S for x in late), late
    assert set(res["detached"]) == {"2:4", "1:3"}
    # the board stayed fed: no watchdog trip in 2 s with a 300 ms watchdog
    assert s.watchdog_events == 0
    s.close()
    assert events_from_record(tmp_path / "session-0.jsonl") == res["events"]


#: On simavr: layer_off mid-stroke (the servo away from neutral), so its effect shows at the pins.
SIMAVR_EVENTS = EVENTS.replace("time_s = 0.6", "time_s = 0.75").replace("time_s = 0.9", "time_s = 1.15")


def _received(log, cmd) -> list[int]:
    """Board cycles at which each frame with command ``cmd`` was wholly received (the pin log
    stamps a frame's bytes when they enter the UART; one character time each)."""
    out = []
    for cycle, group in itertools.groupby(log.uart_rx, key=lambda t: t[0]):
        data = bytes(b for _, b in group)
        end = 0
        for part in data.split(b"\x7f"):
            end += len(part) + 1
            if len(part) > 3 and part[0] == 0x7E and part[3] == cmd:  # 7e LEN SEQ CMD ...
                out.append(cycle + end * CHAR_CYCLES)
    return out


@pytest.mark.hil
def test_mission_cli_on_the_firmware_in_simavr_at_the_pins(simavr_board, tmp_path):
    """``featherstar device mission`` against the firmware in simavr: each event sent on time by
    the host and acted on by the board (the solenoid's pin, layer 1's servo pin) within one servo
    frame of its planned time, counting both; the session file replays into the same list."""
    f = tmp_path / "m.toml"
    f.write_text(SIMAVR_EVENTS)
    rec = tmp_path / "rec.jsonl"
    r = subprocess.run([sys.executable, "-m", "featherstar", "device", "mission", "--events", str(f), "--port",
                        simavr_board.url, "--duration", "2.2", "--record", str(rec), "--json"],
                       capture_output=True, text=True, check=False, timeout=120)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["stopped"] == "end" and set(out["detached"]) == {"2:4", "1:3"}
    ev = out["events"]
    assert [(e["kind"], e["layer"], e["slot"], e["reply"]) for e in ev] == [
        ("detach", 2, 4, "OK"), ("layer_off", 1, 0, "OK"), ("layer_on", 1, 0, "OK"), ("detach", 1, 3, "OK")]
    assert events_from_record(rec) == ev
    late = [e["executed_s"] - e["time_s"] for e in ev]
    assert all(0 <= x < FRAME_S for x in late), late  # the host sends each on time
    # the board acts on the event's last command at once (FIRE) or at its next servo frame (START,
    # STOP): in board cycles, from that command wholly received to the pin
    log = simavr_board.log()
    arm, fire, stop_layer, start = (_received(log, c) for c in (P.Cmd.ARM, P.Cmd.FIRE, P.Cmd.STOP_LAYERS,
                                                                 P.Cmd.START))
    servo = log.pulses("B1")
    (rise_24, w_24), = log.pulses(SOLENOID_2_4)
    (rise_13, w_13), = log.pulses(SOLENOID_1_3)
    assert abs(us(w_24) - 200_000) < 30 and abs(us(w_13) - 200_000) < 30  # the board's default pulse
    t_off, = stop_layer  # layer_off: STOP_LAYERS of layer 1 (the mission stops everything only at its end)
    t_on = min(c for c in start if c > t_off)  # layer_on: START of layer 1, joining the running stroke
    # The board acted on STOP_LAYERS before its reply went out; a frame that began between the
    # request's arrival and then (the loop busy with earlier requests) still has the stroke's pulse.
    acted_off = min(c for c, d in log.sent_frames() if d[1] == P.Cmd.STOP_LAYERS | P.REPLY_BIT and c > t_off)
    after_off = [(c, us(w)) for c, w in servo if acted_off < c < t_on]
    assert after_off and all(abs(w - 1500) < 1 for _, w in after_off)  # neutral from the next frame on
    after_on = [(c, us(w)) for c, w in servo if c > t_on]
    assert any(abs(w - 1500) > 50 for _, w in after_on[:6])  # flapping again
    board = [us(c) / 1e6 for c in (rise_24 - fire[0], after_off[0][0] - acted_off, after_on[0][0] - t_on,
                                   rise_13 - fire[1])]
    assert us(acted_off - t_off) < FRAME_S * 1e6, us(acted_off - t_off)  # acted on within a frame of arrival
    arm_to_pin = [us(c) / 1e6 for c in (rise_24 - arm[0], rise_13 - arm[1])]
    print("simavr mission, host lateness [ms]:", [round(x * 1000, 1) for x in late],
          "board, last command to pin [ms]:", [round(x * 1000, 1) for x in board],
          "detach ARM received to pin [ms]:", [round(x * 1000, 1) for x in arm_to_pin],
          f"STOP_LAYERS received to its reply [ms]: {us(acted_off - t_off) / 1000:.2f}")
    assert board[0] < 0.002 and board[3] < 0.002, board  # FIRE: the solenoid at once
    assert all(0 < x < FRAME_S for x in board[1:3]), board  # STOP / START: the next servo frame
    # for the record: simavr's clock against the host's, START to the second detach's ARM
    first_start = min(start)
    print(f"simavr clock over the mission: {us(arm[1] - first_start) / 1e6:.3f} s board for "
          f"{ev[3]['executed_s']:.3f} s host")


@pytest.mark.parametrize("text, reason", [
    ("[[event]]\ntime_s = 1.0\nlayer_off = 1\n[[event]]\ntime_s = 0.5\nlayer_on = 1\n", "out of order"),
    ("[[event]]\ntime_s = 0.5\ndetach = [1, 2]\n[[event]]\ntime_s = 0.8\ndetach = [1, 2]\n",
     "slot 1:2 is already detached earlier in the mission"),
    ("[[event]]\ntime_s = 0.5\ndetach = [1, 7]\n", "slot must be 1..6, got 7"),
    ("[[event]]\ntime_s = 0.5\ndetach = [3, 1]\n", "layer must be 1..2, got 3"),
    ("[[event]]\ntime_s = 9\nlayer_off = 1\n", "inside the mission (0, 5) s"),
    ("[[event]]\ntime_s = 1\nfly = 1\n", "unknown key 'fly'"),
])
def test_bad_mission_files_are_refused(tmp_path, text, reason):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ValueError, match=re.escape(reason)):
        load_mission(f, _stroke(), duration=5.0)


def test_a_slot_the_board_reports_detached_is_refused_before_anything_runs(make_session, tmp_path):
    f = tmp_path / "m.toml"
    f.write_text("[[event]]\ntime_s = 0.2\ndetach = [1, 1]\n")
    s = make_session()
    s.detach("console", 1, 1)
    s.link_loop.poll_status(uptime=False)
    n = len(s.device.actions())
    with pytest.raises(ValueError, match="1:1 is already detached .by the board."):
        run_mission(s, load_mission(f, _stroke(), duration=1.0))
    assert len(s.device.actions()) == n


def test_a_detach_in_the_cool_down_is_noted_with_the_boards_reason(make_session, tmp_path):
    f = tmp_path / "m.toml"
    f.write_text("[[event]]\ntime_s = 0.1\ndetach = [1, 1]\n[[event]]\ntime_s = 0.5\ndetach = [1, 2]\n")
    res = run_mission(make_session(), load_mission(f, _stroke(), duration=0.7))
    assert [(e["ok"], e["reply"]) for e in res["events"]] == [
        (True, "OK"), (False, "busy (a solenoid pulse or its cool-down is under way)")]
    assert res["stopped"] == "end" and res["detached"] == ["1:1"]


def test_check_events_keeps_the_order_given():
    from featherstar.swim.events import Event

    ev = check_events([Event(0.1, "layer_off", 1), Event(0.1, "layer_on", 1)], 1.0)
    assert [e.kind for e in ev] == ["layer_off", "layer_on"]


def test_mission_cli_json_on_the_twin(tmp_path):
    f = tmp_path / "m.toml"
    f.write_text("[[event]]\ntime_s = 0.3\ndetach = [2, 4]\n")
    rec = tmp_path / "rec.jsonl"
    r = subprocess.run([sys.executable, "-m", "featherstar", "device", "mission", "--events", str(f), "--port",
                        "sim://", "--duration", "0.8", "--record", str(rec), "--json"],
                       capture_output=True, text=True, check=False, timeout=120)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["stopped"] == "end" and out["detached"] == ["2:4"]
    assert out["events"][0] | {"executed_s": 0} == {"time_s": 0.3, "executed_s": 0, "kind": "detach", "layer": 2,
                                                   "slot": 4, "ok": True, "reply": "OK"}
    assert events_from_record(rec) == out["events"]
    bad = tmp_path / "bad.toml"
    bad.write_text("[[event]]\ntime_s = 0.5\ndetach = [1, 2]\n[[event]]\ntime_s = 0.6\ndetach = [1, 2]\n")
    r = subprocess.run([sys.executable, "-m", "featherstar", "device", "mission", "--events", str(bad), "--port",
                        "sim://", "--record", str(tmp_path / "r2.jsonl")],
                       capture_output=True, text=True, check=False, timeout=120)
    assert r.returncode == 2 and "already detached" in r.stderr
    assert not (tmp_path / "r2.jsonl").exists()  # refused before the board was opened


def test_import_featherstar_needs_no_web_stack():
    code = ("import sys, featherstar, featherstar.console.cli, featherstar.console.session; "
            "print(sorted(m for m in ('starlette', 'uvicorn', 'websockets') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]"


@pytest.mark.parametrize("feathers", ["tables", "flexible"])
def test_dry_run_simulates_and_sends_nothing(tmp_path, feathers):
    f = tmp_path / "m.toml"
    f.write_text("[[event]]\ntime_s = 1.0\ndetach = [2, 4]\n[[event]]\ntime_s = 2.0\nlayer_off = 1\n")
    # a port that does not exist: the dry run never opens it
    r = subprocess.run([sys.executable, "-m", "featherstar", "device", "mission", "--events", str(f), "--port",
                        "/dev/does-not-exist", "--duration", "3", "--dry-run", "--json", "--feathers", feathers],
                       capture_output=True, text=True, check=False, timeout=300)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["dry_run"] and [e["kind"] for e in out["events"]] == ["detach", "layer_off"]
    pred = out["predicted"]
    assert out["feathers"] == feathers == pred["summary"]["feathers"]
    assert [e["kind"] for e in pred["summary"]["events"]] == ["detach", "layer_off"]
    assert pred["path_t_xyz_m"][0][0] == 0.0 and pred["path_t_xyz_m"][-1][0] > 2.5


@pytest.mark.parametrize("command", ["mission", "console"])
def test_a_bad_sim_port_option_is_bad_input_not_a_device_error(tmp_path, capsys, command):
    """Console and mission report device errors like every device command: a port option out of
    range (a ValueError) exits 2 naming it; the link's own failures stay exit 4."""
    from featherstar.cli import main

    events = tmp_path / "m.toml"
    events.write_text(EVENTS)
    record = tmp_path / "session.jsonl"
    args = (["device", "mission", "--events", str(events), "--duration", "2"] if command == "mission"
            else ["console", "--http-port", "0"])
    assert main([*args, "--port", "sim://?rig=2", "--record", str(record)]) == 2
    err = capsys.readouterr().err
    assert "rig must be 0" in err and "device error" not in err


def test_mission_cli_interrupted_sends_the_emergency_stop(tmp_path):
    """Ctrl-C during ``device mission``: the board gets ESTOP (a detach pulse under way is cut, as
    tests/device/test_device_estop.py shows at the pins) and stays latched until ``device clear``."""
    import signal
    import time

    ee = tmp_path / "ee.json"
    port = f"sim://?eeprom={ee}"
    f = tmp_path / "m.toml"
    f.write_text("[[event]]\ntime_s = 0.2\ndetach = [2, 4]\n")
    p = subprocess.Popen([sys.executable, "-m", "featherstar", "device", "mission", "--events", str(f), "--port", port,
                          "--duration", "60", "--record", str(tmp_path / "rec.jsonl")],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert p.stdout is not None
        deadline = time.monotonic() + 60
        line = ""
        while "detach" not in line and time.monotonic() < deadline:
            line = p.stdout.readline()
            assert line or p.poll() is None, p.stderr.read() if p.stderr else ""
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 130, err
    assert "emergency stop" in err and "device clear" in err and "Traceback" not in err
    assert json.loads(ee.read_text())["estop"] is True
    r = subprocess.run([sys.executable, "-m", "featherstar", "device", "clear", "--port", port, "--json"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and json.loads(r.stdout)["was_latched"] is True
