"""Every option of every subcommand, given a bad value, is refused: exit 2, the option named on
stderr, no traceback, nothing written (issue 15).

The cases are generated from the argparse parsers (``featherstar.cli.build_parser``): every
option and positional of every subcommand is found by walking the subparsers, so a new option is
covered without editing this file. What is bad for an option follows from its type
(``featherstar.cli_types``): numbers get negative, zero, NaN, inf, 1e308, 1e20, 1e12 and a word; names
an empty string; input files a missing path, a folder, and files of the wrong content: empty, binary,
another kind with the expected suffix (a CSV named .nc, a netCDF named .toml) and a truncated one of
the right kind (``FILE_KINDS``: an input file option without a kind fails
``test_every_file_option_has_a_kind``); outputs a folder, a path under a file and an empty string;
choices an unknown one. A value class an option legitimately accepts is
left out by the documented rules in ``_legit`` (e.g. a hold of 0 s lies inside its range), not by
skipping failures. An option without a checked type fails ``test_every_option_has_a_checked_type``
unless it is in UNCHECKED with a reason.

Runs in-process (``featherstar.cli.main`` with one parser built once) with a per-case alarm.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import signal
from pathlib import Path

import pytest

from featherstar import cli, cli_types

#: A valid command line of each subcommand (positionals first); {D} is the case's data folder.
BASELINES: dict[tuple[str, ...], list[str]] = {
    ("feather", "thrust"): ["--width-mm", "40", "--length-mm", "120", "--rise", "0.1", "--fall", "0.5", "--hold", "0"],
    ("feather", "curve"): ["--width-mm", "40", "--length-mm", "120", "--rise", "0.1", "--fall", "0.5", "--hold", "0",
                           "--inflow-m-s", "0:0.03:3", "--out", "c"],
    ("feather", "modes"): ["--width-mm", "40", "--length-mm", "120"],
    ("feather", "sag"): ["--width-mm", "40", "--length-mm", "120"],
    ("feather", "animate"): ["--width-mm", "40", "--length-mm", "120", "--rise", "0.1", "--fall", "0.5", "--hold", "0",
                             "--out", "a.gif"],
    ("robot", "analyze"): [],
    ("robot", "detach"): ["--objective", "controllability"],
    ("robot", "show"): [],
    ("swim",): [],
    ("warmup",): [],
    ("plan",): ["--goal", "0.5,0.5,0"],
    ("sweep",): ["--grid", "paper"],
    ("optimize",): [],
    ("device", "info"): ["--port", "sim://"],
    ("device", "run"): ["--port", "sim://", "--rise", "0.1", "--fall", "0.5", "--hold", "0"],
    ("device", "detach"): ["1:3", "--port", "sim://"],
    ("device", "refit"): ["1:3", "--port", "sim://"],
    ("device", "estop"): ["--port", "sim://"],
    ("device", "clear"): ["--port", "sim://"],
    ("device", "list"): [],
    ("device", "flash"): ["--port", "/dev/ttyACM0"],
    ("device", "mission"): ["--port", "sim://", "--events", "{D}/events.toml"],
    ("console",): ["--port", "sim://"],
    ("rig", "measure"): ["--port", "sim://?rig=1", "--rise", "0.1", "--fall", "0.5", "--hold", "0", "--out", "rig"],
    ("rig", "plot"): ["{D}/rig.nc", "--out", "c.png"],
    ("track", "swim"): ["{D}/video.mp4", "--out", "t", "--scale", "1000"],
    ("track", "feather"): ["{D}/video.mp4", "--root", "1,1", "--out", "t", "--scale", "1000"],
    ("compare", "swim"): ["--track", "{D}/a.nc", "--sim", "{D}/a.nc"],
    ("compare", "feather"): ["--track", "{D}/a.nc", "--sim", "{D}/a.nc"],
    ("reproduce",): [],
    ("calibrate", "feather"): ["--data", "{D}/a.nc", "--out", "cal", "--fit", "modulus_gpa"],
    ("calibrate", "findings"): [],
    ("calibrate", "swim"): ["--data", "{D}/a.nc", "--out", "cal", "--fit", "axial_drag"],
    ("compare", "thrust"): ["--data", "{D}/a.nc", "--out", "cmp"],
}

#: Options whose plain-string value is not checked by a type, with the reason.
UNCHECKED = {
    ("device", "mission", "--layers-on"): "'' is documented: no layer flaps from t = 0",
}

#: Bad values by class (integers get the integer spelling of 1e12).
NUMBER_CLASSES = {"negative": "-1", "zero": "0", "nan": "nan", "inf": "inf", "1e308": "1e308", "1e20": "1e20",
                  "1e12": "1e12", "word": "abc", "empty": ""}
#: Integer spellings of the large classes (an integer option refuses "1e20" as a spelling alone).
INTEGER_SPELLING = {"1e12": "1000000000000", "1e20": "100000000000000000000"}
#: What each input file option (by dest) reads: its file classes are made of that kind.
FILE_KINDS = {"model_file": "toml", "config": "toml", "events": "toml", "drag_table": "csv", "data": "nc",
              "video": "video", "calibration": "video", "events_log": "jsonl", "track": "nc", "sim": "nc",
              "measurements": "nc", "hex": "hex"}
#: File classes of content (beyond a missing name and a folder): files ``{cls}.{suffix}`` in the data folder.
FILE_CLASSES = ("empty-file", "binary", "other-kind", "truncated")
SUFFIX = {"toml": "toml", "csv": "csv", "nc": "nc", "video": "mp4", "jsonl": "jsonl", "hex": "hex"}
FLAG_ACTIONS = (argparse._StoreTrueAction, argparse._StoreFalseAction, argparse._CountAction,
                argparse._HelpAction, argparse._VersionAction, argparse._StoreConstAction)
#: Seconds a case may take before it counts as started work (the value was accepted).
CASE_ALARM_S = 10


def _commands(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()):
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield path, parser
        return
    for name, sub in subs[0].choices.items():
        yield from _commands(sub, path + (name,))


def _options(parser: argparse.ArgumentParser):
    for a in parser._actions:
        if isinstance(a, FLAG_ACTIONS) or isinstance(a, argparse._SubParsersAction):
            continue
        yield a


def _name(action: argparse.Action) -> str:
    return action.option_strings[-1] if action.option_strings else action.dest


PARSER = cli.build_parser()
COMMANDS = dict(_commands(PARSER))


def _legit(action: argparse.Action, cls: str) -> bool:
    """Whether value class ``cls`` is one the option accepts by its documented meaning."""
    t = action.type
    value = NUMBER_CLASSES[cls]
    if cls in ("nan", "inf", "word", "empty"):
        return False
    v = float(value)
    if hasattr(t, "bounds"):  # a range (design.quantities) or int_at_least: inside it is legitimate
        low, high, integer, low_open = t.bounds
        return (low < v if low_open else low <= v) and v <= high
    if t is cli_types.finite_float:  # any finite number means something (an angle, an offset, a host time)
        return True
    if t is cli_types.positive_float:  # > 0 without a physical ceiling (a scale in px/m, a tolerance)
        return v > 0
    if t is cli_types.nonnegative_float:
        return v >= 0
    raise AssertionError(f"{_name(action)}: no rule for type {t!r}")


def _cases():
    for path, parser in COMMANDS.items():
        for action in _options(parser):
            name = _name(action)
            t = action.type
            if action.choices is not None:
                yield pytest.param(path, action, "bogus-choice", id=f"{' '.join(path)} {name} bogus")
                continue
            if hasattr(t, "bounds") or t in (cli_types.finite_float, cli_types.positive_float,
                                             cli_types.nonnegative_float):
                for cls in NUMBER_CLASSES:
                    if not _legit(action, cls):
                        yield pytest.param(path, action, cls, id=f"{' '.join(path)} {name} {cls}")
            elif t is cli_types.nonempty_str:
                yield pytest.param(path, action, "empty", id=f"{' '.join(path)} {name} empty")
            elif t in (cli_types.input_file, cli_types.input_path):
                for cls in ("missing", "empty") + (("folder",) if t is cli_types.input_file else ()) + FILE_CLASSES:
                    yield pytest.param(path, action, cls, id=f"{' '.join(path)} {name} {cls}")
            elif t is cli_types.output_dir:
                for cls in ("a-file", "under-a-file", "empty"):
                    yield pytest.param(path, action, cls, id=f"{' '.join(path)} {name} {cls}")
            elif getattr(t, "__name__", "") == "output file":
                for cls in ("folder", "under-a-file", "empty"):
                    yield pytest.param(path, action, cls, id=f"{' '.join(path)} {name} {cls}")


def _value(action: argparse.Action, cls: str, data: Path) -> str:
    if cls == "bogus-choice":
        return "bogus"
    if cls in NUMBER_CLASSES:
        v = NUMBER_CLASSES[cls]
        integer = getattr(action.type, "bounds", (0, 0, False, False))[2]
        return INTEGER_SPELLING.get(cls, v) if integer else v
    if cls in FILE_CLASSES:
        return str(data / f"{cls}.{SUFFIX[FILE_KINDS[action.dest]]}")
    return {"missing": str(data / "no-such-file"), "folder": str(data), "a-file": str(data / "a.nc"),
            "under-a-file": str(data / "a.nc" / "x"), "empty": ""}[cls]


def _argv(path, action, value, data: Path, valid_files: bool = False) -> list[str]:
    """The baseline of ``path`` with ``action`` given ``value``; ``valid_files``: the other netCDF inputs
    valid ones (a file-content case must be refused for its own file, not for another's)."""
    base = [a.replace("{D}/a.nc", "{D}/valid.nc" if valid_files else "{D}/a.nc").replace("{D}", str(data))
            for a in BASELINES[path]]
    parser = COMMANDS[path]
    if not action.option_strings:  # a positional: replace its baseline value
        positionals = [a for a in parser._actions if not a.option_strings and not isinstance(a, FLAG_ACTIONS)
                       and not isinstance(a, argparse._SubParsersAction)]
        return list(path) + [value if p is action else base[i] for i, p in enumerate(positionals)] + \
            base[len(positionals):]
    out, i = [], 0
    while i < len(base):  # drop the baseline's own value of the option under test
        if base[i] in action.option_strings:
            i += 2
            continue
        out.append(base[i])
        i += 1
    return list(path) + out + [f"{action.option_strings[-1]}={value}"]


@pytest.fixture(scope="module")
def data(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("fuzz-data")
    (d / "events.toml").write_text("[[event]]\ntime_s = 1.0\ndetach = [1, 3]\n")
    for name in ("rig.nc", "a.nc", "video.mp4"):
        (d / name).write_bytes(b"not really\n")
    _file_classes(d)
    return d


def _file_classes(d: Path) -> None:
    """``{cls}.{suffix}`` for every FILE_CLASSES and kind: empty, seeded random bytes, another kind with
    this suffix, and the first half of a valid file of this kind."""
    import numpy as np
    import xarray as xr

    nc = d / "valid.nc.tmp"
    xr.Dataset({"foo": ("x", np.arange(200.0))}).to_netcdf(nc, engine="h5netcdf")
    netcdf = nc.read_bytes()
    nc.rename(d / "valid.nc")  # the other inputs of a file-content case (compare's --track beside a bad --sim)
    csv_text = (b"width_mm,length_mm,rise_s,fall_s,hold_s,thrust_N,thrust_std_N,repeats\n"
                b"40,120,0.1,0.5,0,0.01,0.0005,5\n")
    truncated = {"toml": b"[[event]]\ntime_s = 1.0\ndetach = [1, ", "csv": b"re,cn\n100,1.2\n1000",
                 "nc": netcdf[: len(netcdf) // 2], "jsonl": b'{"t_host": 1.0, "kind": "ev',
                 "hex": b":100000000C9434000C9446000C9446000C94", "video": _mp4(d)}
    rng = np.random.default_rng(15)
    for kind, suffix in SUFFIX.items():
        (d / f"empty-file.{suffix}").write_bytes(b"")
        (d / f"binary.{suffix}").write_bytes(rng.integers(0, 256, 4096, dtype=np.uint8).tobytes())
        (d / f"other-kind.{suffix}").write_bytes(csv_text if kind in ("nc", "video") else netcdf)
        (d / f"truncated.{suffix}").write_bytes(truncated[kind])


def _mp4(d: Path) -> bytes:
    """The first half of a valid 64 x 64, 10-frame MP4 of noise (the index, written last, is cut
    off), or bytes of an MP4's header where OpenCV is not installed."""
    try:
        import cv2
        import numpy as np
    except ImportError:
        return b"\x00\x00\x00\x18ftypmp42" + bytes(8000)
    path = d / "valid.mp4.tmp.mp4"
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 10, (64, 64))
    rng = np.random.default_rng(16)
    for _ in range(10):
        w.write(rng.integers(0, 256, (64, 64, 3), dtype=np.uint8))
    w.release()
    out = path.read_bytes()
    path.unlink()
    return out[: len(out) // 2]


def test_every_command_has_a_baseline():
    assert set(COMMANDS) <= set(BASELINES), \
        f"add a valid command line to BASELINES for {set(COMMANDS) - set(BASELINES)}"


def test_every_file_option_has_a_kind():
    missing = [f"{' '.join(path)} {_name(a)}" for path, parser in COMMANDS.items() for a in _options(parser)
               if a.type in (cli_types.input_file, cli_types.input_path) and a.dest not in FILE_KINDS]
    assert not missing, "say what these read in FILE_KINDS (their bad-content cases): " + ", ".join(missing)


def test_every_option_has_a_checked_type():
    unchecked = []
    for path, parser in COMMANDS.items():
        for action in _options(parser):
            if action.choices is not None or (path + (_name(action),)) in UNCHECKED:
                continue
            t = action.type
            # a number needs its quantity's physical range: "finite" or "positive" alone lets 1e308 in
            if t is None or t in (float, int, str, cli_types.finite_float, cli_types.positive_float,
                                  cli_types.nonnegative_float):
                unchecked.append(f"{' '.join(path)} {_name(action)}")
    assert not unchecked, ("give these options a featherstar.cli_types type with a physical range "
                           "(cli_types.quantity): " + ", ".join(unchecked))


class _Alarm(Exception):
    pass


@pytest.mark.parametrize(("path", "action", "cls"), list(_cases()))
def test_bad_value_is_refused(path, action, cls, data, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(cli, "build_parser", lambda commands=None: PARSER)
    value = _value(action, cls, data)
    argv = _argv(path, action, value, data, valid_files=cls in FILE_CLASSES)
    before = sorted(p for p in tmp_path.rglob("*"))
    data_before = sorted((p, p.stat().st_size) for p in data.rglob("*"))
    err = io.StringIO()

    def ring(signum, frame):
        raise _Alarm

    old = signal.signal(signal.SIGALRM, ring)
    signal.alarm(CASE_ALARM_S)
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                code = cli.main(argv)
            except SystemExit as exc:
                code = exc.code
    except _Alarm:
        code = "still running after the alarm (value accepted?)"
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    text = err.getvalue()
    assert code == 2, f"{argv}: exit {code!r}; stderr: {text[-500:]}"
    assert "Traceback" not in text
    name = _name(action)
    if cls in FILE_CLASSES:  # a file's content: this file (or its option) is named, not another input's
        named = Path(value).name in text or name in text
    else:
        named = name in text or action.dest in text or bool(action.metavar and str(action.metavar) in text)
    assert named, f"{argv}: the option is not named: {text[-300:]}"
    assert sorted(p for p in tmp_path.rglob("*")) == before, f"{argv}: wrote files"
    assert sorted((p, p.stat().st_size) for p in data.rglob("*")) == data_before


@pytest.mark.parametrize("argv, named", [
    (["swim", "--buoyancy-centre", "1e308,0,0", "--duration", "1"], "--buoyancy-centre '1e308,0,0': robot_offset_m"),
    (["swim", "--tank", "1e308,1,1", "--duration", "1"], "--tank '1e308,1,1': tank_m"),
    (["plan", "--goal", "1e308,0,0"], "--goal '1e308,0,0': goal_m"),
    (["robot", "analyze", "--thrust", "1e308,1e308"], "--thrust '1e308,1e308': layer_thrust_N"),
    (["robot", "detach", "--objective", "thrust", "--weights", "1e308,1,1"], "--weights '1e308,1,1': eq8_weight"),
    (["track", "feather", "{D}/video.mp4", "--root", "1e308,1", "--out", "t", "--scale", "1000"],
     "--root '1e308,1': pixel"),
    (["device", "mission", "--port", "sim://", "--events", "{D}/events.toml", "--layers-on", "1,1"],
     "--layers-on names layer 1 more than once"),
])
def test_comma_separated_numbers_carry_their_range(argv, named, data, tmp_path, monkeypatch, capsys):
    _refused_before_work(argv, named, data, tmp_path, monkeypatch, capsys)


def _refused_before_work(argv, named, data, tmp_path, monkeypatch, capsys) -> None:
    """``featherstar ARGV`` ({D}: the data folder) exits 2 naming ``named``, with no traceback and
    nothing written in the working folder."""
    monkeypatch.chdir(tmp_path)
    assert cli.main([a.replace("{D}", str(data)) for a in argv]) == 2
    err = capsys.readouterr().err
    assert named in err and "Traceback" not in err
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("argv, named", [
    (["swim", "--duration", "1", "--model-file", "{D}/empty.toml"], "sets nothing: expected a [feather]"),
    (["sweep", "--grid", "paper", "--out", "s", "--model-file", "{D}/empty.toml"], "sets nothing"),
    (["sweep", "--grid", "paper", "--out", "s", "--posterior-seed", "100000000000000000000"],
     "--posterior-seed: expected an integer in [1, 4294967295]"),
    (["calibrate", "feather", "--data", "{D}/a.nc", "--out", "cal", "--fit", "modulus_gpa", "--posterior",
      "--seed", "4294967296"], "--seed: expected an integer in [0, 4294967295]"),
    (["calibrate", "feather", "--data", "{D}/a.nc", "--out", "cal", "--fit", "modulus_gpa", "--start", "1e308"],
     "--start '1e308': modulus_gpa 1e+308 is outside the fit's bounds"),
    (["calibrate", "feather", "--data", "{D}/a.nc", "{D}/a.nc", "--out", "cal", "--fit", "modulus_gpa"],
     "more than once"),
])
def test_empty_model_files_and_seeds_beyond_32_bits_are_refused_before_work(argv, named, data, tmp_path,
                                                                              monkeypatch, capsys):
    (data / "empty.toml").write_text("")
    _refused_before_work(argv, named, data, tmp_path, monkeypatch, capsys)


@pytest.mark.parametrize("argv, named", [
    (["swim", "--duration", "1", "--events", "{D}/none.toml"], "holds no events"),
    (["device", "mission", "--port", "sim://", "--events", "{D}/none.toml", "--dry-run"], "holds no events"),
])
def test_empty_events_files_are_refused(argv, named, data, tmp_path, monkeypatch, capsys):
    (data / "none.toml").write_text("# no events yet\n")
    _refused_before_work(argv, named, data, tmp_path, monkeypatch, capsys)


def test_an_empty_events_log_is_refused(tmp_path):
    from featherstar.track.events import read_events

    log = tmp_path / "none.jsonl"
    log.write_text("\n  \n")
    with pytest.raises(ValueError, match="is empty: expected the console's session file"):
        read_events(log)
