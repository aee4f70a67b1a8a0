"""The command-line entry point: strict JSON, exit codes, help."""

import json
import subprocess
import sys

import numpy as np

from featherstar.output import print_json


def test_print_json_is_strict(capsys):
    print_json({"a": float("nan"), "b": [1.0, np.inf, np.float64(2.5)], "c": np.array([1, 2])})
    data = json.loads(capsys.readouterr().out)
    assert data == {"a": None, "b": [1.0, None, 2.5], "c": [1, 2]}


def test_no_command_prints_help_and_exits_2():
    res = subprocess.run([sys.executable, "-m", "featherstar"], capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    for command in ("feather", "sweep", "optimize", "robot", "swim", "device", "rig", "reproduce"):
        assert command in res.stderr
