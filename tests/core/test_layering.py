"""The package's floors: no module imports one on a higher floor (issue 12).

A concept package may import the concepts below it, never one above: physics never reaches for a
command line, a report or a design study. Command-line modules (``*/cli.py``, ``*/*_cli.py``) and the report
sit on the top floor. A new package must be given a floor here before it can land.
"""

from __future__ import annotations

import ast
from pathlib import Path

import featherstar

#: Floor of every top-level module or package (0 is the ground floor: helpers every layer uses).
FLOORS = {
    "constants": 0, "errors": 0, "io": 0, "output": 0, "extras": 0, "integrate": 0,
    "paths": 0, "numba_cache": 0, "lazy": 0, "netcdf": 0, "progress": 0, "figures": 0, "work": 3,
    "stroke": 1, "hydro": 1,
    "feather": 2,
    "design": 3, "robot": 3, "model": 3,
    "cli_types": 3,  # argparse types at the edge, over design's ranges; any command module may use them
    "controllability": 4, "detachment": 4,
    "swim": 5, "sweep": 5, "device": 5,
    "optimize": 6, "rig": 6, "track": 6,
    "calibrate": 7, "console": 7,
}
TOP = 99
PACKAGE = Path(featherstar.__file__).parent


def _floor(module: str) -> int:
    parts = module.split(".")[1:]
    if not parts:
        return 0
    if parts[-1] == "cli" or parts[-1].endswith("_cli") or parts[0] in ("report", "__main__", "warmup"):
        return TOP
    if parts[0] not in FLOORS:
        raise AssertionError(f"module {module}: give the package {parts[0]!r} a floor in FLOORS")
    return FLOORS[parts[0]]


def _imports(path: Path) -> list[str]:
    names = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("featherstar"):
            names.append(node.module)
        elif isinstance(node, ast.Import):
            names += [a.name for a in node.names if a.name.startswith("featherstar")]
    return names


def _module(path: Path) -> str:
    return ".".join(("featherstar",) + path.relative_to(PACKAGE).with_suffix("").parts).removesuffix(".__init__")


def test_no_import_reaches_a_higher_floor():
    upward = []
    for path in sorted(PACKAGE.rglob("*.py")):
        me = _module(path)
        for target in _imports(path):
            if _floor(target) > _floor(me):
                upward.append(f"{me} imports {target}")
    assert upward == []


def test_only_the_entry_point_imports_the_root_cli():
    # Output helpers live in featherstar.output; the root CLI only dispatches.
    users = [_module(p) for p in PACKAGE.rglob("*.py") if "featherstar.cli" in _imports(p)]
    assert sorted(users) == ["featherstar.__main__"]


def test_the_checker_sees_an_upward_import(tmp_path):
    # The rule is not vacuous: a physics module importing the CLI's printer is on the wrong floor.
    assert _floor("featherstar.feather.simulate") < _floor("featherstar.cli")
    assert _floor("featherstar.sweep.runner") < _floor("featherstar.optimize.space")
    bad = tmp_path / "m.py"
    bad.write_text("from featherstar.report.section import Section\n")
    assert any(_floor(t) > _floor("featherstar.feather.kernel") for t in _imports(bad))
