"""Optional extras: the core imports without them, and a command that needs one names it."""

import json
import subprocess
import sys

import pytest

import featherstar.cli as cli

#: The core package and the simulation modules, which must not need the ``plot`` or ``cluster`` extras.
CORE_MODULES = ["featherstar", "featherstar.feather", "featherstar.robot", "featherstar.swim", "featherstar.sweep"]
OPTIONAL = ["dask", "distributed", "matplotlib"]


def test_core_modules_do_not_import_the_optional_dependencies():
    # a fresh interpreter, so nothing imported by other tests counts
    code = ("import importlib, sys\n"
            f"for m in {CORE_MODULES!r}:\n"
            "    importlib.import_module(m)\n"
            f"print(sorted({{k.split('.')[0] for k in sys.modules}} & set({OPTIONAL!r})))\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "[]"


@pytest.mark.parametrize("module, extra", [("matplotlib", "plot")])
def test_a_command_without_its_extra_names_the_extra(monkeypatch, capsys, tmp_path, module, extra):
    monkeypatch.setattr(cli, "COMMAND_MODULES", ["featherstar.robot.cli"])
    monkeypatch.setitem(sys.modules, module, None)          # `import matplotlib` now fails as if not installed
    rc = cli.main(["robot", "show", "--out", str(tmp_path / "top.png")])
    assert rc == 2
    assert f"featherstar[{extra}]" in capsys.readouterr().err


def test_sweep_on_a_cluster_without_dask_names_the_cluster_extra(monkeypatch):
    from featherstar.extras import missing_extra_message

    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(ModuleNotFoundError) as err:
        from featherstar.sweep.distributed import run_distributed

        run_distributed(iter(()), "tcp://127.0.0.1:9", lambda rows: None)
    assert "featherstar[cluster]" in missing_extra_message(err.value)


_HIDE = """
import json, sys
import numpy as np
from featherstar.extras import hide_unused, missing_extra_message
import scipy  # imported already: not hidden
hidden = hide_unused(("dask", "scipy"))
import xarray as xr  # looks for an optional dask, as where it is not installed
late = hide_unused(("h5netcdf",))  # after xarray's import: nothing hidden
ds = xr.Dataset({"a": ("x", np.arange(3.0))})
written = xr.load_dataset(ds.to_netcdf(engine="h5netcdf"), engine="h5netcdf")  # in memory
try:
    import dask.array
    message = None
except ModuleNotFoundError as exc:
    message = missing_extra_message(exc)
print(json.dumps([hidden, late, bool(written.identical(ds)), message, "dask.array" in sys.modules]))
"""


def test_hide_unused_hides_what_is_not_imported_yet_and_xarray_works_as_without_it():
    pytest.importorskip("dask.array")
    res = subprocess.run([sys.executable, "-c", _HIDE], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    hidden, late, identical, message, imported = json.loads(res.stdout)
    assert hidden == ["dask"] and late == [] and identical and not imported
    # an import of a hidden module is featherstar's bug, not a missing extra
    assert "hid as unused" in message and "featherstar[cluster]" not in message


def _imported_by_console_script(*words: str) -> tuple[int, set[str], str]:
    """(exit code, top-level-and-second-level modules imported, stderr) of ``python -m featherstar
    words`` in a fresh process (``-X importtime`` lists every import on stderr)."""
    res = subprocess.run([sys.executable, "-X", "importtime", "-m", "featherstar", *words],
                         capture_output=True, text=True, timeout=300)
    names = {line.rsplit("|", 1)[1].strip() for line in res.stderr.splitlines() if line.startswith("import time:")}
    return res.returncode, names, res.stderr


def test_a_command_that_does_not_use_dask_does_not_import_it():
    pytest.importorskip("dask.array")
    code, names, err = _imported_by_console_script("feather", "thrust", "--width-mm", "40", "--length-mm", "120",
                                                   "--rise", "0.1", "--fall", "0.5", "--hold", "0", "--cycles", "2")
    assert code == 0, err
    # (-X importtime lists an import that the None stopped too, so dask itself may be named:
    # what costs is its array module and distributed, which xarray would import)
    assert "xarray" in names and "dask.array" not in names and "distributed" not in names


def test_sweep_on_a_scheduler_keeps_dask(tmp_path):
    pytest.importorskip("distributed")
    code, names, err = _imported_by_console_script("sweep", "--grid", "paper", "--out", str(tmp_path / "out"),
                                                   "--scheduler", "tcp://127.0.0.1:9", "--scheduler-timeout", "1")
    assert code == 2 and "tcp://127.0.0.1:9" in err and "hid as unused" not in err, err
    assert "distributed" in names
