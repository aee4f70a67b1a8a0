"""The report's track section (quick mode): a simulated swim rendered, tracked, within the targets."""

from __future__ import annotations

import time

from featherstar.report.run import SECTIONS
from featherstar.report.track import TARGETS, reproduce_section


def test_track_section_runs_within_the_tracker_targets(tmp_path):
    assert "featherstar.report.track" in SECTIONS
    t0 = time.perf_counter()
    section = reproduce_section(tmp_path, quick=True)
    elapsed = time.perf_counter() - t0
    assert elapsed < 60, f"quick track section took {elapsed:.1f} s"   # ~10 s alone; the CPU is shared
    (case,) = section.data["cases"]
    assert case["fps"] == 30 and case["frames"] == 121 and case["frames_lost"] == 0
    assert case["position_rms_m"] <= TARGETS["position_rms_m"]
    assert abs(case["mean_speed_error"]) <= TARGETS["mean_speed_rel"]
    assert abs(case["heading_change_error_deg"]) <= TARGETS["heading_deg"]
    assert case["heading_rms_deg"] <= TARGETS["heading_deg"]
    assert section.data["within_targets"] and "all within" in section.markdown
    assert "| mean speed [mm/s] |" in section.markdown
    for name in ("track_path.png", "track_compare.png"):
        assert (tmp_path / name).stat().st_size > 0
    assert not list(tmp_path.glob("*.mp4"))   # the video is drawn in a temporary folder


def test_track_section_without_the_video_extra(tmp_path, monkeypatch):
    from featherstar import track

    def missing(module):
        raise ImportError(f"video tracking needs {module}: pip install 'featherstar[video]'")

    monkeypatch.setattr(track, "require", missing)
    section = reproduce_section(tmp_path, quick=True)
    assert "featherstar[video]" in section.data["skipped"] and "Not run" in section.markdown
