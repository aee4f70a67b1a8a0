"""Helpers shared by the track tests (a module with its own name: `conftest` is ambiguous across folders)."""

from __future__ import annotations

import numpy as np

#: Robustness videos: 640 x 360 view of a 1 m tank (smaller, so the file stays quick).
SMALL = {"width": 640, "height": 360, "px_per_m": 640.0}


def errors(ds, truth):
    """Per-frame position errors (n,) [m] of the tracked frames against the truth, by frame index."""
    ok = ds["quality"].values == 0
    f = ds["frame"].values[ok]
    return np.hypot(ds["x"].values[ok] - truth.x[f], ds["y"].values[ok] - truth.y[f])


def refused(tmp_path, capsys, args, match):
    """`featherstar track swim ARGS --out DIR` exits 2 naming ``match`` on stderr and writes nothing."""
    from featherstar.cli import main

    out = tmp_path / "never"
    code = main(["track", "swim", *args, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2, err
    assert match in err, err
    assert not out.exists()
