"""The top view draws every layer at its own radius, with one legend entry per layer and one for
detached slots whatever the configuration."""

from __future__ import annotations

import dataclasses
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from featherstar.robot import Configuration, regular_robot  # noqa: E402
from featherstar.robot.drawing import draw_top_view  # noqa: E402
from featherstar.robot.layout import Layer, Slot  # noqa: E402


def test_layers_at_their_radius_and_a_consistent_legend():
    base = regular_robot(2, 6, radius=0.05)
    outer = Layer(slots=tuple(Slot(angle=s.angle, radius=0.08, height=s.height) for s in base.layers[1].slots),
                  thrust=1.0, name="layer 2")
    robot = dataclasses.replace(base, layers=(base.layers[0], outer))
    legends = []
    for text in ("111111,111111", "011111,110111", "000000,111111"):
        fig, ax = plt.subplots()
        draw_top_view(Configuration.parse(robot, text), ax=ax)
        legends.append([t.get_text() for t in ax.get_legend().get_texts()])
        # every slot marker lies at its slot's radius (5 cm for layer 1, 8 cm for layer 2)
        radii = sorted({round(math.hypot(x, y), 6) for line in ax.lines if line.get_marker() in ("o", "s")
                        for x, y in line.get_xydata()})
        assert radii == [0.05, 0.08], radii
        plt.close(fig)
    assert legends[0] == legends[1] == legends[2] == ["layer 1 (r = 50 mm)", "layer 2 (r = 80 mm)", "detached / empty"]
