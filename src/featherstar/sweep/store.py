"""The embedded result store: one SQLite file, one row per finished design, keyed by its hash.

SQLite in WAL mode with one transaction per finished chunk: a killed process (Ctrl-C or
kill -9) loses at most the chunk it was simulating, and never leaves a half-written row or a
corrupt file (SQLite's journal rolls an interrupted transaction back on the next open). Several
processes may read and write the same store at once (WAL readers do not block the writer; a
busy writer is waited for up to ``timeout`` seconds, then TimeoutError). Two sweeps sharing a
store may simulate the same missing design twice (each decides what is missing when it starts);
the results are equal, so the row is simply replaced by an identical one. A file that is not a
store of this schema (another SQLite file, a damaged file) is refused with ValueError naming it.
A write that fails for want of room (SQLite's SQLITE_FULL, "database or disk is full"; or the
"disk I/O error" a file-size limit gives) raises ``featherstar.paths.OutputError`` naming the
store and the free space (the CLI exits 2): the failed transaction is rolled back, the designs
committed before stay in the file, and a rerun with room resumes from them.

Row layout (table ``designs``): key (``schema.row_key``, 64 hex, primary key), model_version,
params (JSON of the design's edge-unit values, for people reading the store), status ("ok" or
"diverged"), the results ``schema.RESULTS`` (floats as REAL, NULL for NaN; flags as 0/1), the
per-cycle ``schema.PER_CYCLE`` (float64 little-endian bytes, one per cycle), created (Unix time).
"""

from __future__ import annotations

import json
import logging
import sqlite3
import time
from pathlib import Path
from typing import Callable, Iterable, Iterator, Sequence, TypeVar

import numpy as np

from featherstar.paths import OutputError, output_error
from featherstar.sweep.schema import PER_CYCLE, RESULTS

log = logging.getLogger(__name__)
T = TypeVar("T")

SCHEMA_VERSION = 1
#: Result columns (besides key, params, cycle_mean_thrust) in table order.
SCALARS = tuple(c.name for c in RESULTS)
#: Columns of table designs with their SQLite types, in table order.
TABLE = (("key", "TEXT PRIMARY KEY"), ("model_version", "TEXT NOT NULL"), ("params", "TEXT NOT NULL"),
         ("status", "TEXT NOT NULL"), *((c.name, c.sql) for c in RESULTS), (PER_CYCLE.name, "BLOB NOT NULL"),
         ("created", "REAL NOT NULL"))
_COLUMNS = len(TABLE)
#: Keys asked of SQLite per query (well under its variable limit).
QUERY_BATCH = 500
#: What a failed write leaves, for the user (``featherstar.paths.output_error``).
KEPT_ON_FAILED_WRITE = ("what was stored before is kept in it; make room and run the same command again to resume "
                        "(stored designs are not simulated again)")
#: Extended SQLite codes of I/O errors that are not a failed write (``_write_failed``).
_NOT_WRITES = (sqlite3.SQLITE_IOERR_READ, sqlite3.SQLITE_IOERR_SHORT_READ, sqlite3.SQLITE_IOERR_NOMEM)

_CREATE = (f"CREATE TABLE IF NOT EXISTS designs ({', '.join(f'{name} {kind}' for name, kind in TABLE)})",
           "CREATE TABLE IF NOT EXISTS meta (name TEXT PRIMARY KEY, value TEXT NOT NULL)")


class ResultStore:
    """A SQLite result store at ``path`` (created with its folder if missing).

    Use as a context manager or call ``close()``. Rows are dicts with ``key``, ``params`` (dict),
    ``status``, the SCALARS and ``cycle_mean_thrust`` ((cycles,) float array [N], PER_CYCLE).
    """

    def __init__(self, path: str | Path, timeout: float = 60.0) -> None:
        self.path = Path(path)
        self.timeout = timeout
        if self.path.is_dir():
            raise ValueError(f"result store {str(self.path)!r} is a folder, not a file")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise output_error(self.path, exc, "creating its folder", "nothing was written") from exc
        self._db = sqlite3.connect(self.path, timeout=timeout, isolation_level=None)
        try:
            found = self._retry_busy(self._initialise, "opening it")
        except (ValueError, TimeoutError, OutputError):
            self._db.close()
            raise
        except sqlite3.OperationalError as exc:
            self._db.close()
            raise ValueError(f"result store {self.path} cannot be opened: {exc}") from None
        except sqlite3.DatabaseError as exc:  # not SQLite at all, or a damaged file
            self._db.close()
            raise ValueError(f"result store {self.path} is not a readable featherstar store ({exc}); "
                             f"move it away to start a new one") from None
        if str(found) != str(SCHEMA_VERSION):
            self._db.close()
            raise ValueError(f"store {self.path} has schema version {found}, this featherstar reads {SCHEMA_VERSION}")

    def _initialise(self) -> str:
        """Switch to WAL and create the tables in one write transaction; the schema version found.

        One transaction, so a second process opening the same new file never sees half a schema.
        """
        self._check_foreign()  # read-only: nothing is written into a file that is not ours
        mode = self._db.execute("PRAGMA journal_mode=WAL").fetchone()[0]
        if str(mode).lower() != "wal":  # e.g. a network file system without shared memory
            log.warning("store %s: SQLite refused WAL (journal mode %s); concurrent sweeps will wait "
                        "for each other", self.path, mode)
        self._db.execute("PRAGMA synchronous=NORMAL")
        self._db.execute("BEGIN IMMEDIATE")
        try:
            self._check_foreign()  # again, now that no other writer can be mid-way
            for statement in _CREATE:
                self._db.execute(statement)
            self._db.execute("INSERT OR IGNORE INTO meta VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),))
            found = self._db.execute("SELECT value FROM meta WHERE name='schema_version'").fetchone()[0]
            self._db.execute("COMMIT")
        except BaseException:
            if self._db.in_transaction:
                self._db.execute("ROLLBACK")
            raise
        return str(found)

    def _retry_busy(self, work: Callable[[], T], doing: str) -> T:
        return retry_busy(work, self.path, self.timeout, doing)

    def _check_foreign(self) -> None:
        """ValueError unless the file is empty (new) or has this store's tables and columns."""
        tables = {name for (name,) in self._db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        if not tables:
            return
        columns = [r[1] for r in self._db.execute("PRAGMA table_info(designs)")]
        if not {"designs", "meta"} <= tables or len(columns) != _COLUMNS:
            raise ValueError(f"{self.path} is an SQLite file but not a featherstar result store (tables "
                             f"{sorted(tables)}, {len(columns)} columns in designs, expected {_COLUMNS}); "
                             f"it is left untouched")

    def __enter__(self) -> "ResultStore":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self._db.close()

    def __len__(self) -> int:
        return int(self._select("SELECT COUNT(*) FROM designs")[0][0])

    def put_many(self, rows: Sequence[dict]) -> None:
        """Store finished designs in one transaction (all or none survive a kill)."""
        now = time.time()
        records = [
            (r["key"], r["model_version"], json.dumps(r["params"], sort_keys=True), r["status"],
             *[None if r[c] is None or (isinstance(r[c], float) and np.isnan(r[c])) else float(r[c]) for c in SCALARS],
             np.asarray(r[PER_CYCLE.name], "<f8").tobytes(), now)
            for r in rows
        ]
        def write() -> None:
            with self._db:  # isolation_level=None: `with` alone does not open a transaction
                self._db.execute("BEGIN IMMEDIATE")
                self._db.executemany(f"INSERT OR REPLACE INTO designs VALUES ({', '.join('?' * _COLUMNS)})",
                                     records)

        self._retry_busy(write, f"storing {len(rows)} designs (not stored)")
        log.debug("stored %d designs in %s", len(rows), self.path)

    def _select(self, query: str, args: Sequence = ()) -> list[tuple]:
        """Rows of a read query; a damaged file reads as ValueError naming the store."""
        try:
            return self._retry_busy(lambda: self._db.execute(query, args).fetchall(), "reading it")
        except sqlite3.OperationalError:
            raise
        except sqlite3.DatabaseError as exc:
            raise ValueError(f"result store {self.path} is damaged ({exc}); move it away to start a new one") from None

    def existing(self, keys: Iterable[str]) -> set[str]:
        """The subset of ``keys`` already stored."""
        found: set[str] = set()
        for batch in _batches(list(keys), QUERY_BATCH):
            q = f"SELECT key FROM designs WHERE key IN ({', '.join('?' * len(batch))})"
            found.update(k for (k,) in self._select(q, batch))
        return found

    def get_many(self, keys: Sequence[str]) -> dict[str, dict]:
        """Stored rows of ``keys`` (missing keys are absent from the result)."""
        out: dict[str, dict] = {}
        cols = ("key", "params", "status", *SCALARS, PER_CYCLE.name)
        for batch in _batches(list(keys), QUERY_BATCH):
            q = f"SELECT {', '.join(cols)} FROM designs WHERE key IN ({', '.join('?' * len(batch))})"
            for rec in self._select(q, batch):
                row = dict(zip(cols, rec))
                row["params"] = json.loads(row["params"])
                row[PER_CYCLE.name] = np.frombuffer(row[PER_CYCLE.name], "<f8").copy()
                for c in SCALARS:
                    if row[c] is None:
                        row[c] = float("nan")
                out[row["key"]] = row
        return out

    def integrity_ok(self) -> bool:
        """True when SQLite's integrity check passes."""
        try:
            return self._db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        except sqlite3.DatabaseError:
            return False


def retry_busy(work: Callable[[], T], path: str | Path, timeout: float, doing: str) -> T:
    """``work()`` on the SQLite file ``path``, tried again while SQLite reports it busy, for up to
    ``timeout`` seconds; then TimeoutError naming the file and what was being done.

    SQLite's own busy wait does not cover every case: a WAL switch, a read snapshot that another
    process moved past, or WAL recovery answer SQLITE_BUSY at once, so the wait is done here too.
    A write that fails (disk full, file-size limit, I/O error) raises ``featherstar.paths.OutputError``
    naming the file, what was being done and the free space; SQLite has rolled the transaction back.
    """
    start = time.monotonic()
    delay = 0.002
    while True:
        try:
            return work()
        except sqlite3.OperationalError as exc:
            waited = time.monotonic() - start
            if _write_failed(exc):
                raise output_error(path, exc, doing, KEPT_ON_FAILED_WRITE) from exc
            if not _is_busy(exc):
                raise
            if waited >= timeout:
                raise TimeoutError(f"result store {path} stayed locked by another process for "
                                   f"{waited:.0f} s (limit {timeout:g} s) while {doing}: {exc}") from None
            time.sleep(min(delay, max(timeout - waited, 0.0)))
            delay = min(2 * delay, 0.25)


def _is_busy(exc: sqlite3.OperationalError) -> bool:
    return "locked" in str(exc) or "busy" in str(exc)


def _write_failed(exc: sqlite3.Error) -> bool:
    """Whether SQLite could not write: SQLITE_FULL, or an I/O error other than a read (a file-size
    limit overrun reads as SQLITE_IOERR_WRITE: the kernel's EFBIG is not passed on)."""
    code = getattr(exc, "sqlite_errorcode", None)
    if code is None:  # raised without a result code: by its text only
        return "disk is full" in str(exc) or "disk I/O error" in str(exc)
    return (code & 0xFF) == sqlite3.SQLITE_FULL or ((code & 0xFF) == sqlite3.SQLITE_IOERR and code not in _NOT_WRITES)


def _batches(items: list, size: int) -> Iterator[list]:
    for i in range(0, len(items), size):
        yield items[i:i + size]
