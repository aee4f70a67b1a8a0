"""The command line answers at once: building the parser (``featherstar --help`` and every
``COMMAND --help``) imports none of the heavy libraries. Speed itself is measured by
benchmarks/bench_cli.py, never here; this checks the cause (sys.modules), which cannot be flaky."""

import json
import subprocess
import sys

import pytest

#: Libraries that cost 0.1-0.5 s each to import and that no parser needs.
HEAVY = ("numba", "xarray", "matplotlib", "scipy", "pandas", "dask", "cv2")

_PROBE = """
import json, sys
from featherstar.cli import main
try:
    main({argv!r})
except SystemExit:
    pass
print(json.dumps(sorted(m for m in {heavy!r} if m in sys.modules)), file=sys.stderr)
"""


def _heavy_imports(argv: list[str]) -> list[str]:
    """The heavy modules loaded by running ``featherstar ARGV`` in a fresh interpreter."""
    res = subprocess.run([sys.executable, "-c", _PROBE.format(argv=argv, heavy=HEAVY)],
                         capture_output=True, text=True, timeout=120)
    last = res.stderr.strip().splitlines()[-1]
    return json.loads(last)


def test_top_level_help_imports_no_heavy_library():
    assert _heavy_imports(["--help"]) == []


def _commands() -> list[str]:
    import argparse

    from featherstar.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sorted(sub.choices)


@pytest.mark.parametrize("command", _commands())
def test_command_help_imports_no_heavy_library(command):
    assert _heavy_imports([command, "--help"]) == [], command


def test_probe_sees_a_heavy_import():
    # The probe can fail: a command that computes imports what it needs (modes: scipy.linalg).
    assert "scipy" in _heavy_imports(["feather", "modes", "--width-mm", "40", "--length-mm", "120"])
