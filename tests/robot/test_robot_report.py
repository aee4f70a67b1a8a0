"""The robot section of ``featherstar reproduce`` and the pictures."""


from featherstar.robot import Configuration, paper_robot
from featherstar.robot.drawing import save_top_view, terminal_view
from featherstar.report.robot import reproduce_section


def test_terminal_view_marks_detached_slots():
    text = terminal_view(Configuration.parse(paper_robot(), "011111,111111"))
    assert text.count("x") >= 1 and "011111,111111" in text
    full = terminal_view(Configuration.full(paper_robot()))
    assert "x " not in full.split("attached")[0]


def test_top_view_png(tmp_path):
    p = save_top_view(Configuration.parse(paper_robot(), "011111,111111"), tmp_path / "a.png")
    assert p.stat().st_size > 1000


def test_section_quick(tmp_path):
    s = reproduce_section(tmp_path, quick=True)
    assert (tmp_path / "robot_fig9_single_ring.png").exists()
    assert (tmp_path / "robot_fig10_options.png").exists()
    f10 = s.data["fig10"]["cases"]
    assert f10["option 2 (eq. 8 [1,-1,-1])"]["attached"] == "111111,011011"
    assert f10["option 1 (eq. 9)"]["rank_paper"] == 8
    census = s.data["rank_census"]
    assert sum(census["paper"].values()) == 4096
    assert s.data["scaling"]["beam_matches_exhaustive"] == s.data["scaling"]["cases"]
