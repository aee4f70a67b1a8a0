"""Measure swims and feathers from video (issue 10).

Layout as in trackpy: per-frame detection (:mod:`.detect`), association across frames
(:mod:`.link`), smoothing for speed (:mod:`.smooth`) and pixels-to-metres (:mod:`.scale`) are
separate plain functions; :mod:`.swim` and :mod:`.feather` chain them into a Dataset over time,
:mod:`.compare` sets a tracked run beside a simulated one. Every frame carries a quality flag;
frames where the robot is lost are NaN and flagged, never interpolated.

OpenCV, scikit-image and imageio-ffmpeg are the optional extra ``featherstar[video]``; they are
imported only when a function here needs them (:func:`require`), so ``import featherstar`` works
without them.
"""

from __future__ import annotations

import importlib
from types import ModuleType

#: What each optional module is installed as.
_PACKAGES = {"cv2": "opencv-python-headless", "skimage": "scikit-image", "imageio_ffmpeg": "imageio-ffmpeg"}


def require(module: str) -> ModuleType:
    """Import ``module`` (cv2, skimage, imageio_ffmpeg); ImportError naming the extra if missing."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise ImportError(
            f"video tracking needs {_PACKAGES.get(module.split('.')[0], module)} ({module}): "
            f"pip install 'featherstar[video]'") from exc
