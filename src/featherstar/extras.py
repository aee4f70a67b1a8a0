"""Optional dependencies and the pip extra that installs each (``pyproject.toml``).

``import featherstar`` and the simulation packages need only the core. Plotting imports
matplotlib (pillow writes GIFs) inside the functions that draw, and ``sweep --scheduler``
imports dask's ``distributed`` inside the functions that submit, and ``track`` needs OpenCV, so
only those commands need the extras ``plot``, ``cluster`` and ``video`` (and
``calibrate feather --posterior`` the ``calibrate`` extra: emcee, corner).
"""

from __future__ import annotations

#: Top-level module name -> the extra that installs it.
EXTRAS = {"matplotlib": "plot", "PIL": "plot", "dask": "cluster", "distributed": "cluster",
          "cv2": "video", "skimage": "video", "imageio_ffmpeg": "video", "emcee": "calibrate", "corner": "calibrate"}


def missing_extra_message(exc: ModuleNotFoundError) -> str | None:
    """What to install when ``exc`` is a missing optional dependency; None for any other module."""
    root = (exc.name or "").split(".")[0]
    extra = EXTRAS.get(root)
    if extra is None:
        return None
    return f"this command needs {root}, which is not installed; install it with: pip install 'featherstar[{extra}]'"
