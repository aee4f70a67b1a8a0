"""Small sweeps for the tests: a few designs, 2-3 cycles, 4-6 elements (seconds, not minutes)."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from featherstar.sweep import Axis, Grid, SweepOptions, SweepSpec

SMALL_TOML = """
[grid]
width_mm = [30, 40]
length_mm = {start = 80, stop = 120, step = 40}
hold_s = [0.0, 0.5]

[options]
cycles = 2
elements = 4
"""


#: 96 designs at 5 cycles, 6 elements: a few seconds of simulation one design per chunk, so that a
#: kill lands mid-sweep.
KILL_TOML = """
[grid]
width_mm = {start = 15, stop = 50, step = 5}
length_mm = [80, 100, 120, 140]
hold_s = [0.0, 0.5, 1.0]
[options]
cycles = 5
elements = 6
"""


@pytest.fixture
def kill_toml() -> str:
    """TOML text of 96 designs that take seconds one per chunk (a kill lands mid-sweep)."""
    return KILL_TOML


@pytest.fixture
def small_toml() -> str:
    """TOML text of the same 8 designs as ``small_spec``."""
    return SMALL_TOML


@pytest.fixture
def small_spec() -> SweepSpec:
    """8 designs: width 30/40 mm x length 80/120 mm x hold 0/0.5 s; rise 0.1 s, fall 0.5 s."""
    grid = Grid(axes=(Axis("width_mm", (30.0, 40.0)), Axis("length_mm", (80.0, 120.0)), Axis("hold_s", (0.0, 0.5))))
    return SweepSpec(grid, SweepOptions(cycles=2, elements=4), name="small")


@pytest.fixture
def write_toml(tmp_path: Path):
    """write_toml(text, name='grid.toml') -> path of a TOML file in tmp_path."""

    def _write(text: str, name: str = "grid.toml") -> Path:
        path = tmp_path / name
        path.write_text(textwrap.dedent(text), encoding="utf-8")
        return path

    return _write
