"""The controllers chart's std whisker stays within the data's min-max (never below 0 for thrust
that never is)."""

from __future__ import annotations

import numpy as np
import xarray as xr


def test_controller_whisker_is_clipped_to_the_data(tmp_path, monkeypatch):
    from featherstar.sweep import figures as figures_mod

    # one controller: thrust 0 at five geometries, 1 mN at one: mean 0.17 mN, std 0.37 mN, so
    # mean - std would be -0.2 mN although no geometry gives negative thrust
    widths = np.arange(1.0, 7.0) * 10
    thrust = np.zeros((6, 1, 2))
    thrust[5, 0, 0] = 1e-3
    thrust[:, 0, 1] = 2e-3
    dims = ("width_mm", "length_mm", "rise_s")
    ds = xr.Dataset({"mean_thrust": (dims, thrust), "periodic": (dims, np.ones(thrust.shape, bool))},
                    coords={"width_mm": widths, "length_mm": [120.0], "rise_s": [0.1, 0.5], "fall_s": 0.5,
                            "hold_s": 0.0})
    axes = []
    real = figures_mod.save_figure
    monkeypatch.setattr(figures_mod, "save_figure", lambda fig, stem: (axes.append(fig.axes[0]), real(fig, stem))[1])
    figures_mod.controllers(ds, tmp_path / "controllers")
    from matplotlib.container import ErrorbarContainer

    (err,) = [c for c in axes[0].containers if isinstance(c, ErrorbarContainer)]
    segments = err.lines[2][0].get_segments()
    lows = [min(s[:, 1]) for s in segments]
    highs = [max(s[:, 1]) for s in segments]
    assert min(lows) >= 0.0                                   # mN; the data's min is 0
    assert max(highs) <= 2.0 + 1e-12                          # and its max 2 mN
