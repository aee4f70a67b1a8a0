"""Optional extras: the core imports without them, and a command that needs one names it."""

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
