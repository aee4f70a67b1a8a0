"""``--events-log``: the device's events (host time stamps) on the video's time axis.

A log is JSON Lines, one object per line. Two layouts are read:

- the console's session file (``featherstar console --record``, :mod:`featherstar.console.recorder`):
  a ``session`` header, then records with ``t`` (host wall-clock, Unix seconds) and ``kind``;
  its ``session``, ``end``, ``status`` and ``sample`` records are bookkeeping, not events, and are
  left out;
- a minimal one: ``{"t_host": SECONDS, "kind": "...", ...}`` per line, any other fields kept.

The video's time stamp 0 is at host time ``--video-start-host-time S`` [s], or at a record of
kind ``video_start`` in the log. An event at host time T is at ``T - S - start_at`` on the track's
time axis (video time less ``--start-at``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # only annotations here; the command-line parser imports this module
    import xarray as xr

#: Console session records that are bookkeeping, not events.
NOT_EVENTS = ("session", "end", "status", "sample")
ANCHOR = "video_start"
_TIME_KEYS = ("t_host", "t")


def _host_time(rec: dict, where: str) -> float:
    for key in _TIME_KEYS:
        if key in rec:
            v = rec[key]
            if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
                return float(v)
            raise ValueError(f"{where}: {key} must be a finite number of seconds, got {v!r}")
    raise ValueError(f"{where}: no host time ('t_host' or 't')")


def read_events(path: str | Path) -> tuple[list[dict], float | None]:
    """The events of the log ``path``, each {t_host [s], kind, name, text}, in host-time order,
    and the host time of a ``video_start`` record (None if there is none). ValueError naming
    the file and line when a line is not such a record."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"--events-log {str(p)!r} does not exist")
    try:
        lines = p.read_text(encoding="utf-8").splitlines()
    except UnicodeDecodeError:
        raise ValueError(f"--events-log {str(p)!r} is not a text (JSON Lines) file") from None
    if not any(line.strip() for line in lines):
        raise ValueError(f"--events-log {str(p)!r} is empty: expected the console's session file (JSON Lines "
                         "records with t_host and kind)")
    events, anchor = [], None
    for i, line in enumerate(lines):
        if not line.strip():
            continue
        where = f"--events-log {p.name} line {i + 1}"
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            raise ValueError(f"{where} is not JSON") from None
        if not isinstance(rec, dict) or not isinstance(rec.get("kind"), str):
            raise ValueError(f"{where} is not an event record (a JSON object with a string 'kind')")  # noqa: TRY004 (bad input: ValueError, exit 2)
        t = _host_time(rec, where)
        kind = rec["kind"]
        if kind == ANCHOR:
            if anchor is not None:
                raise ValueError(f"{where}: a second {ANCHOR!r} record")
            anchor = t
            continue
        if kind in NOT_EVENTS:
            continue
        name = next((rec[k] for k in ("event", "name", "command", "phase") if isinstance(rec.get(k), str)), "")
        rest = {k: v for k, v in rec.items() if k not in ("t", "t_host", "mono", "kind")}
        text = rec["text"] if isinstance(rec.get("text"), str) else json.dumps(rest, separators=(",", ":"))
        events.append({"t_host": t, "kind": kind, "name": name, "text": text})
    events.sort(key=lambda e: e["t_host"])
    return events, anchor


def load_log(path: str | Path, video_start_host_time: float | None = None) -> tuple[list[dict], float]:
    """The log's events and the host time [s] of the video's time stamp 0 (the given one or the
    log's ``video_start`` record). ValueError when neither, or they disagree."""
    events, anchor = read_events(path)
    if video_start_host_time is not None:
        if not math.isfinite(video_start_host_time):
            raise ValueError("--video-start-host-time must be a finite number of seconds, "
                             f"got {video_start_host_time!r}")
        if anchor is not None and abs(anchor - video_start_host_time) > 1e-6:
            raise ValueError(f"--video-start-host-time {video_start_host_time} disagrees with the log's "
                             f"{ANCHOR!r} record at {anchor}; give one of them")
        start = float(video_start_host_time)
    elif anchor is not None:
        start = anchor
    else:
        raise ValueError(f"--events-log {str(path)!r} needs --video-start-host-time S (the host time of the "
                         f"video's first time stamp) or a {ANCHOR!r} record in the log")
    return events, start


def add_events(ds: xr.Dataset, path: str | Path, video_start_host_time: float | None = None) -> xr.Dataset:
    """``ds`` (a track) with the log's events over a new ``event`` dimension: event_time [s] on
    the track's time axis, event_host_time [s], event_kind, event_name, event_text, event_in_video
    (inside the first to last frame); attrs say the log and the host time of the video's start."""
    events, start = load_log(path, video_start_host_time)
    host = np.array([e["t_host"] for e in events], float)
    t = host - start - float(ds.attrs.get("start_at_s", 0.0))
    times = ds["time"].values
    out = ds.assign(
        event_time=("event", t,
                    {"units": "s", "long_name": "event on the track's time axis (video time less start_at)"}),
        event_host_time=("event", host, {"units": "s", "long_name": "host wall-clock time (Unix) of the event"}),
        event_kind=("event", np.array([e["kind"] for e in events], dtype=str),
                    {"units": "1", "long_name": "kind of the logged event"}),
        event_name=("event", np.array([e["name"] for e in events], dtype=str),
                    {"units": "1", "long_name": "name of the logged event"}),
        event_text=("event", np.array([e["text"] for e in events], dtype=str),
                    {"units": "1", "long_name": "text of the logged event"}),
        event_in_video=("event", (t >= times[0]) & (t <= times[-1]),
                        {"units": "1", "long_name": "the event falls inside the video"}),
    )
    out.attrs.update(events_log=str(path), video_start_host_time_s=start, events=len(events))
    return out


def event_list(ds: xr.Dataset) -> list[dict]:
    """The events of a track with them (:func:`add_events`) as JSON-ready dicts; [] without."""
    if "event_time" not in ds:
        return []
    return [{"time_s": float(t), "kind": str(k), "name": str(n), "text": str(x), "in_video": bool(v)}
            for t, k, n, x, v in zip(ds["event_time"].values, ds["event_kind"].values, ds["event_name"].values,
                                     ds["event_text"].values, ds["event_in_video"].values)]
