"""The design-study report section (quick mode): figures, comparison with the source, store reuse."""

from __future__ import annotations

from featherstar.report.sweep import P_STAR, reproduce_section


def test_quick_section(tmp_path):
    section = reproduce_section(tmp_path, quick=True)
    data = section.data
    assert data["designs"] == 48 and data["computed"] == 48 and data["grid_cycles"] == 3
    for name in ("heatmap", "controllers", "parameters"):
        for ext in ("png", "svg"):
            assert (tmp_path / "sweep" / f"{name}.{ext}").stat().st_size > 1000
    assert (tmp_path / "sweep" / "sweep.nc").is_file()
    assert "p*" in section.markdown and "controller 1" in section.markdown and "controller 2" in section.markdown
    # p*'s thrust, rank and the controllers' ranks are consistent with the table of controllers.
    assert 1 <= data["p_star"]["rank"] <= 48
    assert data["best"]["mean_thrust_N"] >= data["p_star"]["mean_thrust_N"]
    labels = [c["label"] for c in data["controllers"]]
    assert labels[data["controller_1_rank"] - 1] == "[0.1, 0.5, 0]"
    assert labels[data["controller_2_rank"] - 1] == "[0.1, 1, 1]"
    assert {k: data["p_star"][k] for k in P_STAR} == P_STAR
    # A second report run takes every design (grid and CMA-ES) from the report's store.
    again = reproduce_section(tmp_path, quick=True).data
    assert again["computed"] == 0 and again["cma_es"]["computed"] == 0
