"""A full disk while a sweep writes its store: exit 2 naming the store and the free space, the
designs committed before kept, and a rerun with room resumes from them (real processes, real limits).

The limit is the kernel's: RLIMIT_FSIZE (``ulimit -f``) set in the child, with SIGXFSZ ignored so
that the write past it returns EFBIG (SQLite reports it as SQLITE_IOERR_WRITE), and, where the
tests run as root, a small tmpfs that fills up (SQLite reports SQLITE_FULL).
"""

from __future__ import annotations

import json
import os
import resource
import shutil
import signal
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest
import xarray as xr

from featherstar.paths import OutputError
from featherstar.sweep import ResultStore, load_dataset

#: The 8 designs of ``small_toml``.
DESIGNS = 8
#: File-size limit of the limited run [bytes]: SQLite's WAL index (store.sqlite-shm) takes 32 kB at
#: the first write, and each one-design transaction adds about two 4 kB pages to the WAL, so a
#: 40 kB limit lets the store open and take a design or two, but not all 8 (measured with SQLite
#: 3.40: 2 designs).
LIMIT_BYTES = 40 * 1024
#: Size of the small tmpfs [bytes]: the 32 kB WAL index, the 4 kB store and room in the WAL for a
#: few designs (measured: 4 of the 8).
TMPFS_BYTES = 96 * 1024


def _sweep(config: Path, out: Path, limit: int | None = None) -> subprocess.CompletedProcess:
    """The sweep command, one design per store transaction; with ``limit``, under that file-size limit."""

    cmd = [sys.executable, "-m", "featherstar", "sweep", "--config", str(config), "--out", str(out),
           "--chunk-size", "1", "--no-figures", "--quiet", "--json"]
    if limit is None:
        return subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    size = limit

    def limited() -> None:  # in the child, before exec
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit returns EFBIG, not a kill
        resource.setrlimit(resource.RLIMIT_FSIZE, (size, size))

    return subprocess.run(cmd, capture_output=True, text=True, timeout=300, preexec_fn=limited)


def _keys_in_order(store: Path) -> list[str]:
    """The stored keys in the order they were stored (rowid: rows are only ever added)."""
    with sqlite3.connect(f"file:{store}?mode=ro", uri=True) as db:
        return [k for (k,) in db.execute("SELECT key FROM designs ORDER BY rowid")]


def _check_refusal(res: subprocess.CompletedProcess, store: Path) -> None:
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr, res.stderr
    assert f"could not write {str(store)!r}" in res.stderr and "MB free on its disk" in res.stderr, res.stderr
    assert "run the same command again to resume" in res.stderr
    assert res.stdout == ""  # no JSON result for a sweep that did not finish


def test_file_size_limit_while_storing_exits_2_keeps_a_prefix_and_resumes(write_toml, small_toml, tmp_path):
    config = write_toml(small_toml)
    # First an uninterrupted run: the reference, and it fills numba's kernel cache, whose files
    # the limited run could not write.
    ref = _sweep(config, tmp_path / "ref")
    assert ref.returncode == 0, ref.stderr
    order = _keys_in_order(tmp_path / "ref" / "store.sqlite")
    assert len(order) == DESIGNS

    out = tmp_path / "out"
    store = out / "store.sqlite"
    limited = _sweep(config, out, LIMIT_BYTES)
    if limited.returncode == 0:
        pytest.skip("RLIMIT_FSIZE did not limit SQLite's writes on this machine")
    _check_refusal(limited, store)
    assert "ulimit -f" in limited.stderr  # the limit is named: the disk itself has room
    assert not (out / "sweep.nc").exists()

    # The store opens, is sound, and holds the designs stored before the failed one, equal to the reference's.
    kept_keys = _keys_in_order(store)
    kept = len(kept_keys)
    assert 1 <= kept < DESIGNS, f"the limit must land mid-sweep (kept {kept} of {DESIGNS})"
    assert kept_keys == order[:kept]
    with ResultStore(store) as s, ResultStore(tmp_path / "ref" / "store.sqlite") as r:
        assert s.integrity_ok()
        got, want = s.get_many(kept_keys), r.get_many(kept_keys)
    for key in kept_keys:
        assert got[key]["cycle_mean_thrust"].tolist() == want[key]["cycle_mean_thrust"].tolist()

    # With the limit lifted the same command resumes: only the missing designs are simulated.
    again = _sweep(config, out)
    assert again.returncode == 0, again.stderr
    result = json.loads(again.stdout)
    assert (result["designs"], result["computed"], result["stored"]) == (DESIGNS, DESIGNS - kept, kept)
    assert _keys_in_order(store) == order
    xr.testing.assert_equal(load_dataset(out / "sweep.nc"), load_dataset(tmp_path / "ref" / "sweep.nc"))
    assert result["best"] == json.loads(ref.stdout)["best"]


def test_a_full_disk_exits_2_and_a_rerun_with_room_resumes(write_toml, small_toml, tmp_path):
    """SQLITE_FULL for real: the store on a tmpfs that fills up, then grown (remount) for the rerun."""
    if os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("mounting a small tmpfs needs root and mount(8)")
    disk = tmp_path / "disk"
    disk.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={TMPFS_BYTES}", "tmpfs", str(disk)],
                             capture_output=True, text=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {mounted.stderr.strip()}")
    try:
        config = write_toml(small_toml)
        out = disk / "out"
        store = out / "store.sqlite"
        full = _sweep(config, out)
        _check_refusal(full, store)
        assert "the disk is full" in full.stderr
        with ResultStore(store) as s:
            assert s.integrity_ok()
            kept = len(s)
        assert 1 <= kept < DESIGNS, f"the disk must fill mid-sweep (kept {kept} of {DESIGNS})"

        subprocess.run(["mount", "-o", "remount,size=4m", str(disk)], check=True)
        again = _sweep(config, out)
        assert again.returncode == 0, again.stderr
        result = json.loads(again.stdout)
        assert (result["computed"], result["stored"]) == (DESIGNS - kept, kept)
    finally:
        subprocess.run(["umount", str(disk)], check=True)


ROD_TABLE_FILLER = """
import resource, signal, sys
from featherstar.calibrate.findings.search import _RodTable
from featherstar.paths import OutputError

signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
resource.setrlimit(resource.RLIMIT_FSIZE, ({limit}, {limit}))
table = _RodTable(sys.argv[1])
try:
    for i in range(10_000):
        table.put(f"key{{i}}", {{"note": "x" * 2000}}, 0.01, True)
except OutputError as exc:
    print(i, exc)
finally:
    table.close()
"""


def test_the_findings_rod_table_in_the_store_file_fails_cleanly_too(tmp_path):
    """`calibrate findings` keeps rod speeds in the store's file (its own SQLite table): same error."""
    from featherstar.calibrate.findings.search import ROD_TABLE

    store = tmp_path / "store.sqlite"
    with ResultStore(store):  # a store of the schema, in WAL mode, as a sweep leaves it
        pass
    res = subprocess.run([sys.executable, "-c", ROD_TABLE_FILLER.format(limit=LIMIT_BYTES), str(store)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0 and "Traceback" not in res.stderr, res.stderr
    done, _, message = res.stdout.partition(" ")
    assert int(done) >= 1 and f"could not write {str(store)!r}" in message and "MB free" in message
    with sqlite3.connect(store) as db:
        assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        assert db.execute(f"SELECT COUNT(*) FROM {ROD_TABLE}").fetchone()[0] == int(done)


def test_sqlite_full_is_no_space_and_a_read_error_is_not_a_write():
    """The classification itself: SQLite's codes, as sqlite3 raises them (Python >= 3.11)."""
    from featherstar.paths import is_no_space
    from featherstar.sweep.store import retry_busy

    def raising(code: int, name: str, text: str):
        def work():
            exc = sqlite3.OperationalError(text)
            exc.sqlite_errorcode, exc.sqlite_errorname = code, name
            raise exc
        return work

    with pytest.raises(OutputError, match="the disk is full") as full:
        retry_busy(raising(sqlite3.SQLITE_FULL, "SQLITE_FULL", "database or disk is full"), "s.sqlite", 1.0, "x")
    assert is_no_space(full.value.__cause__)
    with pytest.raises(OutputError, match="SQLITE_IOERR_WRITE"):
        retry_busy(raising(778, "SQLITE_IOERR_WRITE", "disk I/O error"), "s.sqlite", 1.0, "x")
    with pytest.raises(sqlite3.OperationalError):  # a failed read is not a failed write
        retry_busy(raising(sqlite3.SQLITE_IOERR_READ, "SQLITE_IOERR_READ", "disk I/O error"), "s.sqlite", 1.0, "x")
