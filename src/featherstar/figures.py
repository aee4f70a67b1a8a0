"""One place that saves figures: pyplot on the headless backend, written atomically.

``pyplot()`` imports matplotlib only when a function draws (the ``plot`` extra), and picks the Agg
backend only when pyplot is not yet imported, so a notebook or a GUI session keeps its backend.
``save_figure`` writes a figure through :func:`featherstar.io.atomic_path` and closes it.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from types import ModuleType

from featherstar.extras import missing_extra_message
from featherstar.io import atomic_path


def pyplot() -> ModuleType:
    """``matplotlib.pyplot``, on Agg unless a session already chose a backend.

    Without matplotlib: ModuleNotFoundError naming the ``plot`` extra (which the CLI reports)."""
    try:
        import matplotlib
    except ModuleNotFoundError as exc:
        hint = missing_extra_message(exc)
        if hint is None:
            raise
        raise ModuleNotFoundError(hint, name=exc.name) from exc
    if "matplotlib.pyplot" not in sys.modules:  # headless default; never switch a session's backend
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: str | os.PathLike, *, dpi: float, tight: bool = True,
                bbox_inches: str | None = None, format: str | None = None) -> Path:
    """Write ``fig`` atomically at ``path`` and close it; returns ``path``.

    The format is ``format`` or else ``path``'s suffix (PNG when it has none); ``tight`` runs
    ``fig.tight_layout()`` first; ``bbox_inches`` goes to ``savefig`` (e.g. ``"tight"``)."""
    path = Path(path)
    if tight:
        fig.tight_layout()
    fmt = format or path.suffix.lstrip(".") or "png"
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt, dpi=dpi, bbox_inches=bbox_inches)
    pyplot().close(fig)
    return path
