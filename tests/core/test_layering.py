"""The package's floors: no module imports one on a higher floor (issue 12), and no two modules
import each other, directly or round a longer circle (issue 20).

A concept package may import the concepts below it, never one above: physics never reaches for a
command line, a report or a design study. Command-line modules (``*/cli.py``, ``*/*_cli.py``) and the report
sit on the top floor. A new package must be given a floor here before it can land. Circles count
imports inside functions too (a lazy import is still a dependency); only imports under
``if TYPE_CHECKING:`` (annotations, never run) are left out.
"""

from __future__ import annotations

import ast
from pathlib import Path

import featherstar

#: Floor of every top-level module or package (0 is the ground floor: helpers every layer uses).
FLOORS = {
    "constants": 0, "errors": 0, "io": 0, "output": 0, "extras": 0, "integrate": 0,
    "paths": 0, "numba_cache": 0, "lazy": 0, "netcdf": 0, "labelled": 0, "progress": 0, "figures": 0, "sidecar": 0,
    "work": 3,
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


def _runtime_imports(path: Path, known: set[str]) -> set[str]:
    """The featherstar modules ``path`` imports at run time (``from pkg import mod`` names the
    submodule), leaving out ``if TYPE_CHECKING:`` blocks."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skip = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip |= {id(n) for child in node.body for n in ast.walk(child)}
    out = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("featherstar"):
            for alias in node.names:
                sub = f"{node.module}.{alias.name}"
                out.add(sub if sub in known else node.module)
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("featherstar")}
    return out & known


def import_circles(paths: dict[str, Path]) -> list[list[str]]:
    """The strongly connected components of more than one module of the import graph (Tarjan)."""
    known = set(paths)
    graph = {m: sorted(_runtime_imports(p, known) - {m}) for m, p in paths.items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    circles = []

    def visit(v: str) -> None:  # recursion depth is bounded by the package's module count (~250)
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                circles.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return circles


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


def test_no_two_modules_import_each_other():
    paths = {_module(p): p for p in sorted(PACKAGE.rglob("*.py"))}
    assert import_circles(paths) == []


def test_the_circle_checker_sees_a_lazy_circle_and_skips_type_checking(tmp_path):
    pkg = tmp_path / "featherstar"
    pkg.mkdir()
    (pkg / "a.py").write_text("def f():\n    from featherstar.b import g\n")
    (pkg / "b.py").write_text("from featherstar import a\n")
    (pkg / "c.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from featherstar.a import f\n")
    (pkg / "d.py").write_text("from featherstar.c import x\n")
    paths = {f"featherstar.{n}": pkg / f"{n}.py" for n in "abcd"}
    assert import_circles(paths) == [["featherstar.a", "featherstar.b"]]
    (pkg / "a.py").write_text("from featherstar.d import y\n")  # a -> d -> c, c -> a only for types
    assert import_circles(paths) == []
