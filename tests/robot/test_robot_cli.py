"""``featherstar robot analyze|detach|show`` exactly as issue 4 specifies."""

import json

import pytest

import featherstar.cli as cli


@pytest.fixture
def run(monkeypatch, capsys):
    # only this concept's commands: the test does not depend on other packages' CLIs
    monkeypatch.setattr(cli, "COMMAND_MODULES", ["featherstar.robot.cli"])

    def _run(*argv):
        rc = cli.main(list(argv))
        out, err = capsys.readouterr()
        return rc, out, err
    return _run


def test_analyze_json(run):
    rc, out, _ = run("robot", "analyze", "--attached", "111111,011111", "--json")
    assert rc == 0
    d = json.loads(out)
    assert isinstance(d["rank"], int) and d["rank"] == 6
    assert d["wrench"]["T_tot"] == [6.0, 5.0]
    assert d["wrench"]["tau_pitch"][1] == pytest.approx(0.03)          # d/2 (eq. 5, slot 1 removed)
    assert set(d["gramian"]) >= {"min_eig", "trace", "logdet"}
    rc, out, _ = run("robot", "analyze", "--attached", "111111,011111", "--model", "consistent", "--json")
    assert json.loads(out)["rank"] == 4


def test_detach_thrust_and_controllability_json(run):
    rc, out, _ = run("robot", "detach", "--attached", "111111,011111", "--objective", "thrust",
                     "--weights", "1,-1,-1", "--json")
    assert rc == 0
    d = json.loads(out)
    assert d["shed"] == [[2, 4]] and d["attached_after"] == "111111,011011"
    rc, out, _ = run("robot", "detach", "--attached", "111111,111111", "--objective", "thrust",
                     "--weights", "0,1,0", "--signed", "--max-shed", "2", "--json")
    d = json.loads(out)
    assert rc == 0 and len(d["shed"]) <= 2 and d["reading"] == "signed"
    rc, out, _ = run("robot", "detach", "--attached", "111111,011111", "--objective", "controllability", "--json")
    d = json.loads(out)
    assert rc == 0 and d["after"]["rank"] == 8
    assert all(1 <= layer <= 2 and 1 <= slot <= 6 for layer, slot in d["shed"])


def test_show_terminal_and_png(run, tmp_path):
    rc, out, _ = run("robot", "show", "--attached", "111111,011111")
    assert rc == 0 and "x" in out and "111111,011111" in out
    p = tmp_path / "top.png"
    rc, _, _ = run("robot", "show", "--attached", "111111,011111", "--out", str(p))
    assert rc == 0 and p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("argv, named", [
    (["robot", "analyze", "--attached", "11111,011111"], "11111"),
    (["robot", "analyze", "--attached", "111111,01111b"], "'b'"),
    (["robot", "analyze", "--attached", ""], "--attached: expected a non-empty value, got ''"),
    (["robot", "analyze", "--attached", "111111,011111,"], "'111111,011111,'"),
    (["robot", "detach", "--attached", "111111,011111", "--objective", "thrust", "--weights", "1,-1,-1,0"],
     "'1,-1,-1,0'"),
    (["robot", "detach", "--attached", "000011,000001", "--objective", "controllability", "--max-shed", "4"],
     "max shed 4"),
    (["robot", "detach", "--objective", "controllability", "--weights", "1,0,0"], "'1,0,0'"),
    (["robot", "detach", "--attached", "111111,011111", "--objective", "thrust", "--weights", "1,-1"], "'1,-1'"),
    (["robot", "detach", "--attached", "111111,011111", "--objective", "thrust", "--weights", "1,a,2"], "'1,a,2'"),
    (["robot", "detach", "--attached", "000011,000001", "--objective", "thrust", "--weights", "1,0,0",
      "--max-shed", "4"], "4"),
])
def test_bad_input_exit_2_naming_the_value(run, argv, named):
    rc, out, err = run(*argv)
    assert rc == 2 and named in err and out == ""


def test_unknown_robot_file_key(run, tmp_path):
    from featherstar.robot.description import PRESET_DIR

    p = tmp_path / "bad.toml"
    p.write_text((PRESET_DIR / "paper.toml").read_text().replace("[body]", "[body]\nvolume_l = 1"))
    rc, _, err = run("robot", "analyze", "--robot", str(p))
    assert rc == 2 and "volume_l" in err


def test_layer_thrust_option_changes_the_decision(run):
    # with layer 2 idle its missing feather gives no torque: nothing to shed for [1, -1, -1]
    rc, out, _ = run("robot", "detach", "--attached", "111111,011111", "--objective", "thrust",
                     "--weights", "1,-1,-1", "--thrust", "1,0", "--json")
    assert rc == 0 and json.loads(out)["shed"] == []
    rc, _, err = run("robot", "detach", "--attached", "111111,011111", "--objective", "thrust",
                     "--weights", "1,-1,-1", "--thrust", "1", "--json")
    assert rc == 2 and "'1'" in err


def test_show_json(run):
    rc, out, _ = run("robot", "show", "--attached", "011111,111111", "--json")
    d = json.loads(out)
    assert rc == 0 and d["n_attached"] == 11 and d["wrench"]["T_tot"] == 11.0
