"""The command line's progress bar: a callback for library code that takes ``progress(done, total)``.

Library functions take a progress callback and never draw; a command makes a :class:`ProgressBar`
and passes it. The bar is tqdm on stderr, drawn only on a terminal and not with ``-q`` (so logs,
JSON on stdout and pipes stay clean); log records go around it (``featherstar.cli`` wraps every
command in ``logging_redirect_tqdm``).
"""

from __future__ import annotations

import sys
from typing import Any


class ProgressBar:
    """``bar(done, total, label=None)`` updates a tqdm bar on stderr; use as a context manager.

    Args:
        desc: the bar's title (e.g. "animate").
        unit: what is counted (e.g. "frame", "section", "repeat").
        quiet: ``-q``: draw nothing.
    """

    def __init__(self, desc: str, unit: str, quiet: bool = False) -> None:
        self.desc, self.unit = desc, unit
        self.enabled = not quiet and sys.stderr.isatty()
        self.bar: Any = None

    def __call__(self, done: int, total: int, label: str | None = None) -> None:
        if not self.enabled or total <= 0:
            return
        if self.bar is None:
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit=self.unit, file=sys.stderr, desc=self.desc, smoothing=0.1)
        if label is not None:
            self.bar.set_postfix_str(label, refresh=False)
        self.bar.update(min(done, total) - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None

    def __enter__(self) -> "ProgressBar":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
