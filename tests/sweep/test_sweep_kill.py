"""Never lose work, never redo it: a real sweep process killed (kill -9, Ctrl-C) and rerun."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from featherstar.sweep import ResultStore, build_dataset, load_config, load_dataset, run_sweep

#: A batch run in lock-step lanes equals its designs run alone to round-off, not bit for bit
#: (featherstar.feather.simulate.LANES; tests/feather/test_lanes.py).
ROUND_OFF = 1e-12

#: The designs of the ``kill_toml`` fixture (conftest.py).
DESIGNS = 96
#: Give up waiting for the first stored rows after this long [s] (imports take about 1-2 s).
WAIT_S = 120.0


def _sweep_cmd(config: Path, out: Path, chunk_size: int = 1) -> list[str]:
    """The sweep command: one design per chunk for the run to be killed (a row every few ms); reruns
    take the default 32 (the chunk size is not part of a design's key, so it reuses the same rows)."""
    return [sys.executable, "-m", "featherstar", "sweep", "--config", str(config), "--out", str(out),
            "--chunk-size", str(chunk_size), "--no-figures", "--quiet", "--json"]


def _rows(store: Path) -> int:
    if not store.exists():
        return 0
    try:
        with sqlite3.connect(f"file:{store}?mode=ro", uri=True, timeout=5) as db:
            return int(db.execute("SELECT COUNT(*) FROM designs").fetchone()[0])
    except sqlite3.OperationalError:  # the table is not created yet
        return 0


def _start_and_interrupt(config: Path, out: Path, sig: int, after_rows: int) -> tuple[int, int]:
    """Start a sweep, send ``sig`` once ``after_rows`` designs are stored; (return code, rows)."""
    store = out / "store.sqlite"
    proc = subprocess.Popen(_sweep_cmd(config, out), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + WAIT_S
        while _rows(store) < after_rows:
            if proc.poll() is not None:
                pytest.fail(f"sweep ended before it could be interrupted: {proc.stderr.read().decode()}")
            if time.monotonic() > deadline:
                pytest.fail("no stored rows appeared in time")
            time.sleep(0.005)
        os.kill(proc.pid, sig)
        code = proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()
    return code, _rows(store)


def _rerun(config: Path, out: Path) -> dict:
    res = subprocess.run(_sweep_cmd(config, out, 32), capture_output=True, text=True, timeout=300, check=True)
    return json.loads(res.stdout)


def test_kill_9_loses_at_most_a_chunk_and_reruns_only_the_missing(write_toml, kill_toml, tmp_path):
    config = write_toml(kill_toml)
    out = tmp_path / "out"
    code, kept = _start_and_interrupt(config, out, signal.SIGKILL, after_rows=3)
    assert code == -signal.SIGKILL
    assert 3 <= kept < DESIGNS, f"the kill must land mid-sweep (kept {kept} of {DESIGNS})"
    with ResultStore(out / "store.sqlite") as store:
        assert store.integrity_ok()
    assert not (out / "sweep.nc").exists(), "a killed sweep leaves no (partial) dataset"

    second = _rerun(config, out)
    assert (second["designs"], second["computed"], second["stored"]) == (DESIGNS, DESIGNS - kept, kept)
    third = _rerun(config, out)
    assert third["computed"] == 0 and third["stored"] == DESIGNS
    assert third["best"] == second["best"]

    # The resumed sweep's results equal those of one uninterrupted run.
    spec = load_config(config)
    with ResultStore(tmp_path / "clean.sqlite") as store:
        run_sweep(spec, store)
        clean = build_dataset(spec, store)
    resumed = load_dataset(out / "sweep.nc")
    np.testing.assert_allclose(resumed.cycle_mean_thrust.values, clean.cycle_mean_thrust.values, rtol=ROUND_OFF, atol=0)
    leftovers = [p.name for p in out.iterdir() if p.name.startswith(".")]
    assert leftovers == [], f"temporary files left behind: {leftovers}"


def test_ctrl_c_exits_130_and_keeps_finished_designs(write_toml, kill_toml, tmp_path):
    config = write_toml(kill_toml)
    out = tmp_path / "out"
    code, kept = _start_and_interrupt(config, out, signal.SIGINT, after_rows=2)
    assert code == 130
    assert 2 <= kept < DESIGNS
    second = _rerun(config, out)
    assert second["computed"] == DESIGNS - kept


def test_two_sweeps_sharing_one_store(write_toml, small_toml, tmp_path):
    """Two processes start the same sweep at once on one new store (WAL, busy timeout): both finish,
    each design is stored once, and the results are those of a sweep run alone."""
    config = write_toml(small_toml)
    store = tmp_path / "shared.sqlite"
    cmds = [[sys.executable, "-m", "featherstar", "sweep", "--config", str(config), "--out", str(tmp_path / name),
             "--store", str(store), "--chunk-size", "1", "--no-figures", "--quiet", "--json"] for name in "ab"]
    procs = [subprocess.Popen(c, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for c in cmds]
    results = []
    for p in procs:
        out, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
        results.append(json.loads(out))
    assert [r["designs"] for r in results] == [8, 8]
    # Each decided what was missing when it started, so together they computed 8 to 16 designs.
    assert 8 <= sum(r["computed"] for r in results) <= 16
    with ResultStore(store) as s:
        assert len(s) == 8 and s.integrity_ok()
    spec = load_config(config)
    with ResultStore(tmp_path / "alone.sqlite") as s:
        run_sweep(spec, s)
        alone = build_dataset(spec, s)
    for name in "ab":
        ds = load_dataset(tmp_path / name / "sweep.nc")
        np.testing.assert_allclose(ds.cycle_mean_thrust.values, alone.cycle_mean_thrust.values, rtol=ROUND_OFF, atol=0)
