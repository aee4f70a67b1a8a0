"""Event labels on the swim path figures never print over each other, and one label is not
repeated for runs that shed the same slot at the same time and place."""

from __future__ import annotations

import itertools

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.text import Text  # noqa: E402

from featherstar.robot import Configuration, paper_robot  # noqa: E402
from featherstar.swim import Event, SwimOptions, swim  # noqa: E402
from featherstar.swim.figures import _events  # noqa: E402


def test_event_labels_do_not_overlap():
    c = Configuration.full(paper_robot())
    opts = SwimOptions(duration=6.0, thrust_source="robot", buoyancy_centre=(0.0, 0.0, 0.0))
    runs = [swim(c, opts, [Event(2.0, "detach", 1, s), Event(4.0, "detach", 2, s)]) for s in (1, 2, 3, 4)]
    runs.append(swim(c, opts, [Event(2.0, "detach", 1, 1)]))   # the same event as the first run's
    fig, ax = plt.subplots(figsize=(10, 4.4))
    for ds in runs:
        p = ds["position"].values
        ax.plot(p[:, 0], p[:, 1])
        _events(ax, ds, 0, 1)
    fig.canvas.draw()
    texts = [t for t in ax.texts if "@" in t.get_text()]
    assert sorted(t.get_text() for t in texts) == sorted(
        [f"L1S{s} @2s" for s in (1, 2, 3, 4)] + [f"L2S{s} @4s" for s in (1, 2, 3, 4)])
    renderer = fig.canvas.get_renderer()
    boxes = [Text.get_window_extent(t, renderer) for t in texts]  # the text itself, not its leader line
    for a, b in itertools.combinations(boxes, 2):
        assert not a.overlaps(b), (a, b)
    plt.close(fig)
