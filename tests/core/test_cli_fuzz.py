"""Every option of every subcommand, given a bad value, is refused: exit 2, the option named on
stderr, no traceback, nothing written (issue 15).

The cases are generated from the argparse parsers (``featherstar.cli.build_parser``): every
option and positional of every subcommand is found by walking the subparsers, so a new option is
covered without editing this file. What is bad for an option follows from its type
(``featherstar.cli_types``): numbers get negative, zero, NaN, inf, 1e308, 1e12 and a word; names
an empty string; input files a missing path and a folder; outputs a folder, a path under a file
and an empty string; choices an unknown one. A value class an option legitimately accepts is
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
NUMBER_CLASSES = {"negative": "-1", "zero": "0", "nan": "nan", "inf": "inf", "1e308": "1e308", "1e12": "1e12",
                  "word": "abc", "empty": ""}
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
                for cls in ("missing", "empty") + (("folder",) if t is cli_types.input_file else ()):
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
        return "1000000000000" if (cls == "1e12" and integer) else v
    return {"missing": str(data / "no-such-file"), "folder": str(data), "a-file": str(data / "a.nc"),
            "under-a-file": str(data / "a.nc" / "x"), "empty": ""}[cls]


def _argv(path, action, value, data: Path) -> list[str]:
    base = [a.replace("{D}", str(data)) for a in BASELINES[path]]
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
    return d


def test_every_command_has_a_baseline():
    assert set(COMMANDS) <= set(BASELINES), \
        f"add a valid command line to BASELINES for {set(COMMANDS) - set(BASELINES)}"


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
    argv = _argv(path, action, value, data)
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
    assert name in text or action.dest in text or (action.metavar and str(action.metavar) in text), \
        f"{argv}: the option is not named: {text[-300:]}"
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
