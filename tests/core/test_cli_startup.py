"""The command line answers at once (issue 14): the parser is built for the command line at hand.

``featherstar --help`` lists the commands from ``featherstar.cli.COMMANDS`` without importing any
command module, and ``featherstar CMD ...`` imports only CMD's modules; none of them imports
numpy or a heavy library to build its parser (the defaults and choices a parser shows live in light
modules: feather/choices.py, sweep/defaults.py, ...). Speed itself is measured by benchmarks/bench_cli.py, never
here; this checks the cause (sys.modules), which cannot be flaky. The table cannot drift from the
modules: the same commands, the same help lines and the same parsers, built lazily or all at once.
"""

import argparse
import json
import subprocess
import sys

import pytest

from featherstar import cli

#: Libraries that cost 0.1-0.5 s each to import and that no parser needs.
HEAVY = ("numba", "xarray", "matplotlib", "scipy", "pandas", "dask", "cv2")
#: ... and numpy (0.2 s of a 0.3 s budget): no help imports it either (issue 14).
NO_HELP_IMPORTS = ("numpy", *HEAVY)

_PROBE = """
import json, sys
from featherstar.cli import main
try:
    main({argv!r})
except SystemExit:
    pass
print(json.dumps(sorted(m for m in {watch!r} if m in sys.modules)), file=sys.stderr)
"""


def _loaded(argv: list[str], watch) -> list[str]:
    """Which of the modules ``watch`` running ``featherstar ARGV`` loads, in a fresh interpreter."""
    res = subprocess.run([sys.executable, "-c", _PROBE.format(argv=argv, watch=tuple(watch))],
                         capture_output=True, text=True, timeout=120)
    last = res.stderr.strip().splitlines()[-1]
    return json.loads(last)


def _heavy_imports(argv: list[str]) -> list[str]:
    return _loaded(argv, HEAVY)


_PROBE_EACH = """
import json, sys
from featherstar.cli import main
watch, seen = {watch!r}, {{}}
for argv in {argvs!r}:
    try:
        main(argv)
    except SystemExit:
        pass
    now = [m for m in watch if m in sys.modules and not any(m in v for v in seen.values())]
    seen[" ".join(argv)] = now
print(json.dumps(seen), file=sys.stderr)
"""


def _first_loaded_by(argvs: list[list[str]], watch) -> dict[str, list[str]]:
    """``featherstar ARGV`` for each of ``argvs`` in turn, in one fresh interpreter: which of
    ``watch`` each loads first (a module counts for the first command line that loaded it)."""
    res = subprocess.run([sys.executable, "-c", _PROBE_EACH.format(argvs=argvs, watch=tuple(watch))],
                         capture_output=True, text=True, timeout=120)
    return json.loads(res.stderr.strip().splitlines()[-1])


def _subparsers(parser: argparse.ArgumentParser) -> argparse._SubParsersAction | None:
    return next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)


def _helps(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()):
    """(path, help text) of the parser and of every parser below it."""
    yield path, parser.format_help()
    sub = _subparsers(parser)
    for name, child in (sub.choices.items() if sub else ()):
        yield from _helps(child, path + (name,))


FULL = cli.build_parser()


def test_top_level_help_imports_no_command_module_and_no_heavy_library():
    # numpy too: 0.1-0.2 s of the 0.3 s, and listing the commands needs none of it
    assert _loaded(["--help"], (*HEAVY, "numpy", *cli.COMMAND_MODULES)) == []


def test_top_level_help_is_the_one_of_the_full_parser():
    assert cli.build_parser([]).format_help() == FULL.format_help()


def test_table_lists_every_command_with_the_modules_help_line():
    sub = _subparsers(FULL)
    assert list(sub.choices) == list(cli.COMMANDS)
    helps = {a.dest: a.help for a in sub._choices_actions}
    assert helps == {name: c.help for name, c in cli.COMMANDS.items()}


@pytest.mark.parametrize("command", list(cli.COMMANDS))
def test_command_built_from_its_own_modules_is_the_full_one(command):
    lazy = _subparsers(cli.build_parser([command])).choices[command]
    full = _subparsers(FULL).choices[command]
    assert dict(_helps(lazy)) == dict(_helps(full))


def test_a_command_imports_only_its_own_modules():
    assert _loaded(["robot", "--help"], cli.COMMAND_MODULES) == ["featherstar.robot.cli"]
    assert _loaded(["compare", "--help"], cli.COMMAND_MODULES) == ["featherstar.calibrate.cli",
                                                                   "featherstar.track.cli"]


#: Every parser's path below the top: ("feather",), ("feather", "thrust"), ...
PATHS = [path for path, _ in _helps(FULL) if path]


@pytest.mark.parametrize("command", list(cli.COMMANDS))
def test_command_and_subcommand_helps_import_no_heavy_library_nor_numpy(command):
    # COMMAND --help, then each SUBCOMMAND's --help, in one interpreter: none loads any of them
    argvs = [[*path, "--help"] for path in PATHS if path[0] == command]
    loaded = _first_loaded_by(argvs, NO_HELP_IMPORTS)
    assert list(loaded) == [" ".join(a) for a in argvs]
    assert {argv: mods for argv, mods in loaded.items() if mods} == {}


def test_every_subcommand_is_probed():
    # The subcommands of the commands with subcommands are in PATHS (a command's own parser only
    # would leave the probe above blind to `device mission --help`, built by another module).
    assert {("feather", "thrust"), ("device", "mission"), ("compare", "thrust"), ("calibrate", "swim")} <= set(PATHS)
    assert {path[0] for path in PATHS} == set(cli.COMMANDS)


def test_probe_sees_a_heavy_import():
    # The probe can fail: a command that computes imports what it needs (thrust: the compiled kernel).
    assert "numba" in _heavy_imports(["feather", "thrust", "--width-mm", "40", "--length-mm", "120", "--rise", "0.1",
                                      "--fall", "0.5", "--hold", "0", "--cycles", "1"])


def test_probe_of_each_command_line_names_the_one_that_imports():
    # ... and names the command line that loaded it, not the helps before or after it
    modes = ["feather", "modes", "--width-mm", "40", "--length-mm", "120", "--json"]
    loaded = _first_loaded_by([["feather", "--help"], modes, ["feather", "sag", "--help"]], ("numpy", "scipy"))
    assert loaded == {"feather --help": [], " ".join(modes): ["numpy"], "feather sag --help": []}


@pytest.mark.parametrize(("argv", "command"), [
    (["--help"], None), ([], None), (["--version"], None), (["-v", "-q", "robot", "analyze"], "robot"),
    (["nosuch", "--help"], None), (["--", "swim"], "swim"), (["plan", "--goal", "1,0,0"], "plan"),
])
def test_command_in(argv, command):
    assert cli.command_in(argv) == command


def test_an_unknown_command_is_refused_naming_every_command(capsys):
    assert cli.main(["nosuch"]) == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'nosuch'" in err and all(name in err for name in cli.COMMANDS)


def test_unknown_name_for_build_parser_is_refused():
    with pytest.raises(ValueError, match="unknown command.*'nosuch'.*expected one of feather"):
        cli.build_parser(["nosuch"])


def test_global_flags_before_the_command(capsys):
    assert cli.main(["-q", "robot", "analyze", "--attached", "111111,111111", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["rank"] >= 1


def test_a_profiled_command_still_writes_its_profile(tmp_path):
    """The console script skips the interpreter's teardown, but not under a profiler: cProfile's
    file is written at exit (cProfile itself swallows the command's exit code)."""
    prof = tmp_path / "cli.prof"
    proc = subprocess.run([sys.executable, "-m", "cProfile", "-o", str(prof), "-m", "featherstar", "feather",
                           "thrust", "--width-mm", "0"], capture_output=True, text=True)
    assert "--width-mm" in proc.stderr
    assert prof.is_file() and prof.stat().st_size > 0
