"""Speed of the video tracker on one core, against plain decoding in the same process.

Renders a 4 s, 60 fps, 1280 x 720 H.264 video of the robot (featherstar.track.render; ArUco
marker on the body), then times on one core (cv2.setNumThreads(1)): decoding every frame to grey
(the baseline: no tracker can be faster), ``featherstar.track.swim.track_swim`` with the ArUco
detector, and with the blob detector (its background pass included). Prints frames per second,
the ratio to decoding, and the position RMS against the truth. Issue 10's targets: ArUco >= 60
fps, blob >= 30 fps.

    .venv/bin/python benchmarks/bench_track.py
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import cv2
import numpy as np

from featherstar.track import render
from featherstar.track.scale import from_scale
from featherstar.track.swim import SwimTrackOptions, track_swim
from featherstar.track.video import frames
from timing import best_of


def main() -> None:
    cv2.setNumThreads(1)
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "bench.mp4"
        truth = render.render_swim(path, *render.arc_path(4.0, 60), fps=60, seed=1)
        n = len(truth.t)
        t_dec, _ = best_of(
            lambda: sum(1 for _, _, f in frames(path) if cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) is not None), 2)
        print(f"1280 x 720 H.264, {n} frames at 60 fps, one core")
        print(f"  decode + grey (baseline): {n / t_dec:7.1f} fps")
        for det in ("aruco", "blob"):
            t, ds = best_of(
                lambda det=det: track_swim(path, from_scale(truth.px_per_m), SwimTrackOptions(detector=det)), 2)
            ok = ds["quality"].values == 0
            f = ds["frame"].values[ok]
            rms = np.sqrt(np.mean((ds["x"].values[ok] - truth.x[f]) ** 2 + (ds["y"].values[ok] - truth.y[f]) ** 2))
            print(f"  {det:5s} track_swim:         {n / t:7.1f} fps  ({t / t_dec:.2f} x decoding time), "
                  f"position RMS {1e3 * rms:.3f} mm, {int((~ok).sum())} frames lost")


if __name__ == "__main__":
    main()
