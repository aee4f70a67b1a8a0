"""Cases of the outside fuzz report that were still accepted or vague (exit 0 with a clamped or
absurd value, a binary file named by the parser's complaint, a traceback): each refused before
work, exit 2, naming the flag or the file, the value and what was expected."""

from __future__ import annotations

import argparse
import re

import numpy as np
import pytest

from featherstar import cli, cli_types
from featherstar.calibrate.least_squares import checked_start
from featherstar.io import check_text_file

THRUST_CSV = ("width_mm,length_mm,rise_s,fall_s,hold_s,thrust_N,thrust_std_N,repeats\n"
              "40,120,0.1,0.5,0,0.0107,0.0005,5\n")


def _refused(argv, named, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    before = sorted(tmp_path.rglob("*"))
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    for needle in named:
        assert needle in err, err
    assert sorted(tmp_path.rglob("*")) == before


@pytest.mark.parametrize("value", ["-1", "0", "1e20", "1e308"])
def test_calibrate_swim_initial_outside_the_fit_bounds_is_refused(value, tmp_path, monkeypatch, capsys):
    # was: clamped onto the bound without a word, and the fit ran (exit 0)
    data = tmp_path / "swim.csv"
    data.write_text("time_s,x_m,y_m\n0,0,0\n0.1,0.001,0\n0.2,0.002,0\n0.3,0.003,0\n")
    _refused(["calibrate", "swim", "--data", str(data), "--out", "cal", "--fit", "axial_drag",
              "--configuration", "111111,111111", "--controller", "0.1,0.5,0", f"--initial={value}"],
             [f"--initial '{value}'", "axial_drag", "outside the fit's bounds [0.05, 20]"],
             tmp_path, monkeypatch, capsys)


def test_a_start_outside_the_bounds_is_refused_by_the_library_too():
    assert checked_start([1.0], ["e"], np.array([0.5]), np.array([2.0])).tolist() == [1.0]
    with pytest.raises(ValueError, match=r"start e 3 is outside the fit's bounds \[0.5, 2\]"):
        checked_start([3.0], ["e"], np.array([0.5]), np.array([2.0]))


def test_start_values_names_the_flag_and_the_bound():
    assert cli_types.start_values("1,2", "--x", {"a": (0, 1), "b": (0, 5)}) == (1.0, 2.0)
    with pytest.raises(ValueError, match=r"--x '1,9': b 9 is outside the fit's bounds \[0, 5\]"):
        cli_types.start_values("1,9", "--x", {"a": (0, 1), "b": (0, 5)})


@pytest.mark.parametrize("argv, flag", [
    (["track", "feather", "{V}", "--root", "1,1", "--out", "t", "--scale", "2000",
      "--design", "40,120,0.1,0.5,0,91"], "--design"),
    (["calibrate", "feather", "--data", "{C}", "--out", "cal", "--fit", "modulus_gpa",
      "--shape-design", "40,120,0.1,0.5,0,91"], "--shape-design"),
])
def test_a_design_amplitude_past_90_deg_is_refused_naming_the_flag(argv, flag, tmp_path, monkeypatch, capsys):
    # was: track feather ran (exit 0); calibrate named the shape file, not the flag
    (tmp_path / "v.mp4").write_bytes(b"not a video")
    (tmp_path / "s.csv").write_text("time_s,s_m,x_m,z_m\n0,0,0,0\n")
    argv = [a.replace("{V}", str(tmp_path / "v.mp4")).replace("{C}", str(tmp_path / "s.csv")) for a in argv]
    _refused(argv, [f"{flag} '40,120,0.1,0.5,0,91'", "amplitude_deg", "(0, 90]", "got 91.0"],
             tmp_path, monkeypatch, capsys)


@pytest.mark.parametrize("ruler, named", [
    ("0,0,100,0,1e308", "ruler_m must be a finite number in (0, 100]"),
    ("0,0,100,0,0", "ruler_m must be a finite number in (0, 100]"),
    ("0,0,1e20,0,1", "pixel must be a finite number in [-100000, 100000]"),
    ("0,0,100,0,1e-9", "gives a scale of 1e+11 px/m: px_per_m must be"),
    ("5,5,5,5,1", "ruler end points must differ"),
])
@pytest.mark.parametrize("command", ["swim", "feather"])
def test_a_ruler_carries_its_ranges(command, ruler, named, tmp_path, monkeypatch, capsys):
    # was: --ruler ...,1e308 tracked at 1e-306 px/m (exit 0, an overflow warning)
    (tmp_path / "v.mp4").write_bytes(b"not a video")
    root = ["--root", "1,1"] if command == "feather" else []
    _refused(["track", command, str(tmp_path / "v.mp4"), *root, "--out", "t", "--ruler", ruler],
             [f"--ruler '{ruler}'", named], tmp_path, monkeypatch, capsys)


@pytest.mark.parametrize("content, named", [
    (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", "is not a text file (expected CSV in UTF-8)"),
    (b"\x89HDF\r\n\x1a\n\x00\x00\x00\x00", "is not a text file (expected CSV in UTF-8)"),
    (b"time_s,x\x00_m\n", "is not a text file (expected CSV in UTF-8)"),
    (b"", "is empty (expected CSV in UTF-8)"),
    (b"\n \n", "is empty (expected CSV in UTF-8)"),
])
@pytest.mark.parametrize("command", [["calibrate", "feather", "--fit", "modulus_gpa"], ["compare", "thrust"]])
def test_a_binary_or_empty_csv_is_named_as_one(command, content, named, tmp_path, monkeypatch, capsys):
    # was: "its columns fit no known kind" (the header of a PNG read as column names)
    data = tmp_path / "d.csv"
    data.write_bytes(content)
    _refused([*command, "--data", str(data), "--out", "o"], [f"data file '{data}' {named}"],
             tmp_path, monkeypatch, capsys)


def test_check_text_file_accepts_utf8_text_cut_in_a_character(tmp_path):
    f = tmp_path / "t.csv"
    f.write_bytes(b"a\n" + "\u00b5".encode() * 40000)   # 80,002 bytes: the 64 KiB head cuts one in two
    check_text_file(f, "data file", "CSV")


@pytest.mark.parametrize("make, text, span", [
    (lambda: cli_types.int_at_least(1, 4294967295), "1e20", "in [1, 4294967295]"),
    (lambda: cli_types.int_at_least(0), "2.5", ">= 0"),
    (lambda: cli_types.quantity("elements"), "1e20", "in [2, 400]"),
])
def test_an_integer_spelled_as_a_float_names_the_range(make, text, span):
    # was: "expected an integer, got '1e20'" (no range)
    pattern = re.escape(f"expected an integer {span}") + ".* got '" + re.escape(text)
    with pytest.raises(argparse.ArgumentTypeError, match=pattern):
        make()(text)


def test_compare_thrust_of_one_design_prints_no_rank(tmp_path, monkeypatch, capsys):
    # was: a TypeError traceback after the simulation (a Spearman coefficient of None formatted)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "d.csv").write_text(THRUST_CSV)
    assert cli.main(["compare", "thrust", "--data", "d.csv", "--out", "c", "--cycles", "2", "--no-figures"]) == 0
    assert "rank agreement: not defined for 1 design(s) (needs at least 3)" in capsys.readouterr().out
