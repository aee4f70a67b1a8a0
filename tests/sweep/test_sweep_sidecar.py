"""``featherstar sweep`` writes its outputs in a helper process (``featherstar.sidecar``) that imported
xarray, h5netcdf and matplotlib while the sweep simulated: the same outputs and summary as when
it writes them itself, its errors reported as before, and the helper really used by the command.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time

import pytest
import xarray as xr

from featherstar.cli import main
from featherstar.sweep import load_dataset, summary
from processes import wait_gone

#: What differs between two runs into two folders: the paths and the time taken.
_RUN_SPECIFIC = ("store", "dataset", "files", "elapsed_s")


def _sweep(capsys, monkeypatch, helper: bool, *args: str) -> tuple[int, dict | None, str]:
    monkeypatch.setattr(summary, "helper_worthwhile", lambda figures, own_process: helper)
    code = main(["sweep", *args, "--json", "--quiet"])
    captured = capsys.readouterr()
    return code, json.loads(captured.out) if code == 0 else None, captured.err


def _without_history(ds: xr.Dataset) -> xr.Dataset:
    return ds.assign_attrs(history="")


def test_the_helper_writes_what_this_process_would(tmp_path, capsys, monkeypatch, write_toml, small_toml):
    config = str(write_toml(small_toml))
    results, files = {}, {}
    for helper in (False, True):
        out = tmp_path / f"helper-{helper}"
        code, result, err = _sweep(capsys, monkeypatch, helper, "--config", config, "--out", str(out),
                                   "--suggest", "2")
        assert code == 0, err
        results[helper] = {k: v for k, v in result.items() if k not in _RUN_SPECIFIC}
        files[helper] = [f.removeprefix(str(out)) for f in result["files"]]
    assert results[True] == results[False]
    assert files[True] == files[False] and any(f.endswith("heatmap.png") for f in files[True])
    xr.testing.assert_identical(_without_history(load_dataset(tmp_path / "helper-True" / "sweep.nc")),
                                _without_history(load_dataset(tmp_path / "helper-False" / "sweep.nc")))
    # A warm rerun through the helper reuses the outputs, as one in this process does.
    code, again, err = _sweep(capsys, monkeypatch, True, "--config", config, "--out", str(tmp_path / "helper-True"))
    assert code == 0 and again["outputs_reused"] and again["computed"] == 0, err


@pytest.mark.parametrize("helper", [False, True])
def test_an_output_that_cannot_be_written_exits_2_naming_it(tmp_path, capsys, monkeypatch, write_toml, small_toml,
                                                            helper):
    out = tmp_path / "out"
    (out / "sweep.nc").mkdir(parents=True)  # a folder where the Dataset's file goes: the rename fails
    code, _, err = _sweep(capsys, monkeypatch, helper, "--config", str(write_toml(small_toml)), "--out", str(out),
                          "--no-figures")
    assert code == 2, err
    assert "sweep.nc" in err and "Traceback" not in err


def test_the_command_runs_its_last_step_in_the_helper(tmp_path, write_toml, small_toml):
    """A fresh process (no threads: the helper is used), with the debug log that names both processes."""
    res = subprocess.run([sys.executable, "-m", "featherstar", "-vv", "sweep", "--config", str(write_toml(small_toml)),
                          "--out", str(tmp_path / "out"), "--json"],  # no --quiet: it silences the log
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    started = re.search(r"sidecar: helper process (\d+) started by (\d+)", res.stderr)
    assert started, res.stderr
    ran = re.search(r"sidecar: process (\d+) runs write_and_summarise", res.stderr)
    assert ran and ran.group(1) == started.group(1) != started.group(2), res.stderr
    assert json.loads(res.stdout)["computed"] == 8


def test_a_helper_only_for_a_process_of_its_own_with_the_imports_still_to_do(monkeypatch):
    import h5netcdf  # noqa: F401 - this test process then has them all: a helper would only cost its fork

    monkeypatch.setattr("featherstar.sidecar.sidecar_useful", lambda: True)
    assert not summary.helper_worthwhile(figures=False, own_process=True)
    monkeypatch.delitem(sys.modules, "h5netcdf")
    assert summary.helper_worthwhile(figures=False, own_process=True)
    assert not summary.helper_worthwhile(figures=False, own_process=False)  # main() called from Python
    monkeypatch.setattr("featherstar.sidecar.sidecar_useful", lambda: False)  # not Linux, one core, threads
    assert not summary.helper_worthwhile(figures=False, own_process=True)


def test_ctrl_c_while_the_helper_writes_lets_it_finish_every_output(tmp_path, write_toml, small_toml):
    """Ctrl-C (SIGINT to the whole process group, as a terminal sends it) once the helper has started
    the outputs: the command exits 130, and the outputs are whole and listed in the manifest, no
    temporary file is left, and a rerun finds them up to date."""
    config, out = str(write_toml(small_toml)), tmp_path / "out"
    cmd = [sys.executable, "-m", "featherstar", "-vv", "sweep", "--config", config, "--out", str(out), "--json"]
    log = tmp_path / "stderr.txt"
    with open(log, "w") as err:  # a file, not a pipe: the debug log must never block the command
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err, start_new_session=True)
    try:
        for _ in range(12_000):  # up to 2 minutes for the start and the 8 designs
            if "runs write_and_summarise" in log.read_text() or proc.poll() is not None:
                break
            time.sleep(0.01)
        assert proc.poll() is None, f"the command ended before the signal: {log.read_text()[-2000:]}"
        assert "runs write_and_summarise" in log.read_text(), "the helper never started the outputs"
        os.killpg(proc.pid, signal.SIGINT)
        code = proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert code in (130, 0)  # 0 only if the outputs were done before the signal landed
    manifest = json.loads((out / "manifest.json").read_text())
    names = {entry["name"] for entry in manifest["files"]}
    assert "sweep.nc" in names and "figures/heatmap.svg" in names
    assert not [p.name for p in out.rglob(".*") if p.is_file()]  # atomic writes' temporary files
    load_dataset(out / "sweep.nc")
    rerun = subprocess.run([sys.executable, "-m", "featherstar", "sweep", "--config", config, "--out", str(out),
                            "--json", "--quiet"], capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    assert json.loads(rerun.stdout)["outputs_reused"]


#: This test process: a step that dies only in the helper (a fork of it) runs normally here.
_THIS_PROCESS = os.getpid()


def _dies_in_the_helper(*step):
    if os.getpid() != _THIS_PROCESS:
        os.kill(os.getpid(), signal.SIGKILL)  # as the kernel's out-of-memory killer would
    return _REAL_STEP(*step)


_REAL_STEP = summary.write_and_summarise


def test_a_helper_that_dies_leaves_the_outputs_to_this_process(tmp_path, capsys, caplog, monkeypatch, write_toml,
                                                                small_toml):
    monkeypatch.setattr(summary, "write_and_summarise", _dies_in_the_helper)
    out = tmp_path / "out"
    code, result, err = _sweep(capsys, monkeypatch, True, "--config", str(write_toml(small_toml)), "--out", str(out))
    assert code == 0, err
    assert "died (exit code -9); writing the outputs in this process instead" in caplog.text
    assert result["computed"] == 8 and not result["outputs_reused"]
    assert load_dataset(out / "sweep.nc").sizes["width_mm"] == 2


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="watches the helper in /proc")
def test_kill_9_of_the_command_leaves_no_helper_behind(tmp_path, write_toml, kill_toml):
    log = tmp_path / "stderr.txt"
    cmd = [sys.executable, "-m", "featherstar", "-vv", "sweep", "--config", str(write_toml(kill_toml)),
           "--out", str(tmp_path / "out"), "--chunk-size", "1", "--no-figures", "--json"]
    with open(log, "w") as err:
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err)
    try:
        helper = None
        for _ in range(12_000):  # up to 2 minutes for the start and the first stored design
            found = re.search(r"sidecar: helper process (\d+) started", log.read_text())
            if found and (tmp_path / "out" / "store.sqlite").exists() or proc.poll() is not None:
                helper = int(found.group(1)) if found else None
                break
            time.sleep(0.01)
        assert proc.poll() is None and helper is not None, log.read_text()[-2000:]
        proc.kill()
        proc.wait()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    # the helper finishes its imports, reads the end of file and exits
    assert wait_gone(helper), f"helper {helper} outlived the killed command"


_PREPARE = """
import json, sys
from featherstar.sweep.summary import prepare_steps
before = set(sys.modules)
for step in prepare_steps(figures=True):
    step()  # the helper swallows a failing step (it only loses the head start): here it must pass
print(json.dumps(sorted(m for m in ("xarray", "h5netcdf", "matplotlib.pyplot", "featherstar.sweep.figures",
                                    "dask.array", "distributed", "scipy")
                        if m in sys.modules and m not in before)))
"""


def test_the_prepare_steps_import_what_the_outputs_need_in_a_fresh_process():
    """... and not dask, though it is installed here (the cluster extra): the helper hides it
    (``extras.hide_unused``), or xarray would import its array module and scheduler, and with
    them scipy, for arrays that are all NumPy's."""
    pytest.importorskip("dask.array")
    pytest.importorskip("distributed")
    res = subprocess.run([sys.executable, "-c", _PREPARE], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout) == ["featherstar.sweep.figures", "h5netcdf", "matplotlib.pyplot", "xarray"]
