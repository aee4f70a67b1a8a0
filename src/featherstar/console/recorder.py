"""The session file: one JSON object per line (JSON Lines), schema in docs/console.md.

Every record has ``t`` (host wall-clock time, Unix seconds, for aligning with a video) and
``mono`` (host monotonic seconds since the session began, for intervals) and ``kind``. The first
record is the ``session`` header naming the schema version. Lines are written and flushed one at
a time, so a killed process leaves every finished record readable (only the last line can be
cut short, and :func:`read_session` says so rather than guessing).
"""

from __future__ import annotations

import json
import logging
import math
import os
import threading
import time
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)

SCHEMA = "featherstar-console-session"
SCHEMA_VERSION = 1
#: Record kinds, each described in docs/console.md.
KINDS = ("session", "command", "reply", "refused", "event", "status", "sample", "link", "mission", "end")


def _finite(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


class Recorder:
    """Appends records to ``path`` (created with its folder; an existing file is refused, so a
    session never overwrites another's record)."""

    def __init__(self, path: str | os.PathLike, header: dict | None = None):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._f = open(self.path, "x", encoding="utf-8")  # noqa: SIM115 - open for the session
        except FileExistsError:
            raise ValueError(f"session file {str(self.path)!r} already exists; choose another --record path") from None
        self._lock = threading.Lock()
        self._mono0 = time.monotonic()
        self.records = 0
        self.write("session", schema=SCHEMA, version=SCHEMA_VERSION, **(header or {}))

    def mono(self, mono: float | None = None) -> float:
        """Seconds since the session began, of ``time.monotonic()`` value ``mono`` (default now)."""
        return (time.monotonic() if mono is None else mono) - self._mono0

    def write(self, kind: str, *, mono: float | None = None, **fields: Any) -> None:
        if kind not in KINDS:
            raise ValueError(f"record kind must be one of {KINDS}, got {kind!r}")
        now_mono = time.monotonic() if mono is None else mono
        t = time.time() - (time.monotonic() - now_mono)
        rec = {"t": round(t, 6), "mono": round(now_mono - self._mono0, 6), "kind": kind, **fields}
        line = json.dumps(_finite(rec), allow_nan=False, separators=(",", ":"))
        with self._lock:
            if self._f.closed:
                return
            self._f.write(line + "\n")
            self._f.flush()
            self.records += 1

    def close(self, **fields: Any) -> None:
        with self._lock:
            closed = self._f.closed
        if not closed:
            self.write("end", records=self.records + 1, **fields)
            with self._lock:
                self._f.close()


def read_session(path: str | os.PathLike) -> list[dict]:
    """The records of a session file. ValueError naming the line when one is not a record of this
    schema; a cut-short last line (a killed process) is dropped with a warning."""
    p = Path(path)
    lines = p.read_text(encoding="utf-8").splitlines()
    out = []
    for i, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            if i == len(lines) - 1:
                log.warning("session file %s: last line is cut short (the recorder was killed); dropped", p)
                break
            raise ValueError(f"session file {p.name}: line {i + 1} is not JSON") from None
        if not isinstance(rec, dict) or rec.get("kind") not in KINDS or "t" not in rec:
            raise ValueError(f"session file {p.name}: line {i + 1} is not a session record")
        out.append(rec)
    if not out or out[0]["kind"] != "session" or out[0].get("schema") != SCHEMA:
        raise ValueError(f"{p.name} is not a featherstar console session file (no {SCHEMA} header)")
    if out[0].get("version") != SCHEMA_VERSION:
        raise ValueError(f"session file {p.name} has schema version {out[0].get('version')}, "
                         f"this featherstar reads {SCHEMA_VERSION}")
    return out
