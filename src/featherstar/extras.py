"""Optional dependencies and the pip extra that installs each (``pyproject.toml``).

``import featherstar`` and the simulation packages need only the core. Plotting imports
matplotlib (pillow writes GIFs) inside the functions that draw, and ``sweep --scheduler``
imports dask's ``distributed`` inside the functions that submit, and ``track`` needs OpenCV, so
only those commands need the extras ``plot``, ``cluster`` and ``video`` (and
``calibrate feather --posterior`` the ``calibrate`` extra: emcee, corner).

Where an extra is installed, other libraries may import it for nothing: xarray imports
``dask.array`` (and with it scipy.fft and scipy.sparse) at its first Variable, for an isinstance
check, and ``dask.distributed`` at every ``to_netcdf``, to look up a scheduler, whatever the
arrays. That was 0.5-1 s of CPU time in every command that makes a Dataset (``feather thrust``
took 1.5 s in all, the sweep's outputs 2 s of imports). A command of its own process that does
not use dask hides it (:func:`hide_unused`), and xarray then works as without the extra.
"""

from __future__ import annotations

import sys

#: Top-level module name -> the extra that installs it.
EXTRAS = {"matplotlib": "plot", "PIL": "plot", "dask": "cluster", "distributed": "cluster",
          "cv2": "video", "skimage": "video", "imageio_ffmpeg": "video", "emcee": "calibrate", "corner": "calibrate"}


#: Optional modules that only a command asking for them uses (dask: ``sweep --scheduler``).
UNUSED_UNLESS_ASKED = ("dask",)
#: The modules :func:`hide_unused` hid in this process.
_HIDDEN: set[str] = set()


def hide_unused(names: tuple[str, ...] = UNUSED_UNLESS_ASKED) -> tuple[str, ...]:
    """Make ``import name`` fail with ImportError in this process, as if not installed, for each
    of ``names`` not imported yet; return those hidden (none once xarray is imported).

    For a process that is one command's whole work (the console script, the sweep's helper)
    when the command does not use them: a None in ``sys.modules`` stops the import (the import
    system's documented rule), and xarray, which looks for an optional dask, takes the
    ImportError as its absence. It must come before xarray's import, which notes then whether
    dask is available (its dask chunk manager would later import dask unguarded), so once xarray
    is imported nothing is hidden. Never call it in a process that may go on to other work (a
    notebook, a test)."""
    if "xarray" in sys.modules:
        return ()
    hidden = tuple(name for name in names if name not in sys.modules)
    for name in hidden:
        sys.modules[name] = None  # type: ignore[assignment]
    _HIDDEN.update(hidden)
    return hidden


def missing_extra_message(exc: ModuleNotFoundError) -> str | None:
    """What to install when ``exc`` is a missing optional dependency, or that a module
    :func:`hide_unused` hid was imported after all (a bug); None for any other module."""
    root = (exc.name or "").split(".")[0]
    if root in _HIDDEN:
        return (f"this command imported {root}, which it hid as unused (featherstar.extras.hide_unused): "
                f"a bug in featherstar, please report it")
    extra = EXTRAS.get(root)
    if extra is None:
        return None
    return f"this command needs {root}, which is not installed; install it with: pip install 'featherstar[{extra}]'"
