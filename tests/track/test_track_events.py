"""--events-log: device events with host time stamps put on the video's time axis.

The synthetic robot speeds up from 0.05 to 0.15 m/s at the moment of a detachment; the log says
when (host time); after alignment the tracked speed's step must sit at the event's time.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr
from track_helpers import SMALL, refused

from featherstar.cli import main
from featherstar.track import render
from featherstar.track.events import add_events, read_events
from featherstar.track.scale import from_scale
from featherstar.track.swim import SwimTrackOptions, summary, track_swim

HOST0 = 1_760_000_000.25        # host time of the video's first time stamp [s]
DETACH_VIDEO_S = 1.2            # when the robot speeds up, video time [s]
FPS = 30


@pytest.fixture(scope="module")
def step_video(video_dir):
    t = np.arange(round(2.4 * FPS)) / FPS
    v1, v2 = 0.05, 0.15
    x = 0.2 + np.where(t < DETACH_VIDEO_S, v1 * t, v1 * DETACH_VIDEO_S + v2 * (t - DETACH_VIDEO_S))
    y = np.full_like(t, 0.25)
    speed = np.where(t < DETACH_VIDEO_S, v1, v2)
    path = video_dir / "step.mp4"
    render.render_swim(path, t, x, y, np.zeros_like(t), speed, fps=FPS, seed=21, body_r=0.06, **SMALL)
    return path


def _log(path, lines):
    path.write_text("".join(json.dumps(rec) + "\n" for rec in lines))
    return path


def _minimal(tmp_path):
    return _log(tmp_path / "events.jsonl", [
        {"t_host": HOST0 - 3.0, "kind": "command", "name": "START", "layers": [1]},
        {"t_host": HOST0 + DETACH_VIDEO_S, "kind": "event", "name": "detach", "layer": 1, "slot": 4},
        {"t_host": HOST0 + 10.0, "kind": "command", "name": "STOP"},
    ])


def test_detachment_lines_up_with_the_speed_step(step_video, tmp_path):
    ds = track_swim(step_video, from_scale(640.0), SwimTrackOptions(start_at=0.5))
    ds = add_events(ds, _minimal(tmp_path), HOST0)
    assert list(ds["event_name"].values) == ["START", "detach", "STOP"]
    assert list(ds["event_in_video"].values) == [False, True, False]
    t_ev = float(ds["event_time"].values[1])
    assert t_ev == pytest.approx(DETACH_VIDEO_S - 0.5, abs=1e-6)     # on the track's axis (less --start-at)
    t, v = ds["time"].values, ds["speed"].values
    k = np.flatnonzero(np.isfinite(v) & (v >= 0.10))[0]              # the speed crosses mid-step ...
    t_cross = np.interp(0.10, v[k - 1:k + 1], t[k - 1:k + 1])
    assert abs(t_cross - t_ev) <= 1.0 / FPS                           # ... within a frame of the event
    ev = summary(ds)["events"]
    assert ev[1]["name"] == "detach" and ev[1]["time_s"] == pytest.approx(0.7) and '"slot":4' in ev[1]["text"]


def test_console_session_file_and_video_start_record(step_video, tmp_path, capsys):
    log = _log(tmp_path / "session.jsonl", [
        {"t": HOST0 - 5, "mono": 0.0, "kind": "session", "schema": "featherstar-console-session", "version": 1},
        {"t": HOST0 - 1, "mono": 4.0, "kind": "status", "status": {}},
        {"t": HOST0, "mono": 5.0, "kind": "video_start"},
        {"t": HOST0 + 0.4, "mono": 5.4, "kind": "command", "text": "FIRE 1:4", "source": "page"},
        {"t": HOST0 + 0.45, "mono": 5.45, "kind": "event", "text": "detached 1:4", "event": "DETACHED", "arg": 4},
        {"t": HOST0 + 0.5, "mono": 5.5, "kind": "sample", "n": 1},
        {"t": HOST0 + 3, "mono": 8.0, "kind": "end", "records": 7},
    ])
    out = tmp_path / "run"
    assert main(["track", "swim", str(step_video), "--scale", "640", "--events-log", str(log), "--out", str(out),
                 "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert [(e["kind"], e["name"]) for e in s["events"]] == [("command", ""), ("event", "DETACHED")]
    assert s["events"][1]["time_s"] == pytest.approx(0.45) and s["events"][1]["text"] == "detached 1:4"
    with xr.open_dataset(out / "track.nc", engine="h5netcdf") as ds:
        assert ds["event_time"].attrs["units"] == "s" and ds.attrs["video_start_host_time_s"] == HOST0
        assert list(ds["event_kind"].values) == ["command", "event"]



def test_bad_logs_refused(step_video, tmp_path, capsys):
    v = [str(step_video), "--scale", "640"]
    log = _minimal(tmp_path)
    refused(tmp_path, capsys, [*v, "--events-log", str(log)], "needs --video-start-host-time")
    refused(tmp_path, capsys, [*v, "--video-start-host-time", "5"], "which is not given")
    refused(tmp_path, capsys, [*v, "--events-log", str(tmp_path / "none.jsonl"), "--video-start-host-time", "0"],
             "does not exist")
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"t_host": 1, "kind": "event"}\nnot json\n')
    refused(tmp_path, capsys, [*v, "--events-log", str(bad), "--video-start-host-time", "0"], "line 2 is not JSON")
    bad.write_text('{"kind": "event"}\n')
    refused(tmp_path, capsys, [*v, "--events-log", str(bad), "--video-start-host-time", "0"], "no host time")
    bad.write_text('{"t_host": "soon", "kind": "event"}\n')
    refused(tmp_path, capsys, [*v, "--events-log", str(bad), "--video-start-host-time", "0"], "finite number")
    bad.write_text('{"t_host": 3, "kind": "video_start"}\n')
    refused(tmp_path, capsys, [*v, "--events-log", str(bad), "--video-start-host-time", "0"], "disagrees")


def test_read_events_skips_bookkeeping(tmp_path):
    log = _log(tmp_path / "s.jsonl", [{"t": 2.0, "kind": "end"}, {"t": 1.0, "kind": "reply", "text": "OK"},
                                      {"t_host": 0.5, "kind": "command", "command": "ARM"}])
    events, anchor = read_events(log)
    assert anchor is None and [e["kind"] for e in events] == ["command", "reply"] and events[0]["name"] == "ARM"
