"""argparse value types shared by every command-line module: bad values are refused at parsing.

Each type turns one command-line string into a checked value or raises
``argparse.ArgumentTypeError``; argparse then prints ``argument --width-mm: ...`` (the option
named) and exits 2 before any work starts. A quantity's physical range comes from
``featherstar.design.ranges`` (``quantity("width_mm")``), so a CLI flag, a config file and the
library refuse the same values with the same reason.

The lowest floor beside ``errors`` and ``io``: imports nothing heavy (``--help`` stays fast).
"""

from __future__ import annotations

import argparse
import math
from typing import Callable

from featherstar.design.ranges import RANGES, Range

def _number(text: str) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def finite_float(text: str) -> float:
    """Any finite number (NaN and infinities refused)."""
    v = _number(text)
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return v


def positive_float(text: str) -> float:
    """A finite number > 0."""
    v = finite_float(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return v


def nonnegative_float(text: str) -> float:
    """A finite number >= 0."""
    v = finite_float(text)
    if v < 0:
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0, got {text!r}")
    return v


def _integer(text: str) -> int:
    try:
        return int(text)
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None


def int_at_least(minimum: int, maximum: int | None = None, reason: str = "") -> Callable[[str], int]:
    """An integer in [minimum, maximum] (no upper bound when ``maximum`` is None)."""
    def parse(text: str) -> int:
        v = _integer(text)
        if v < minimum or (maximum is not None and v > maximum):
            span = f">= {minimum}" if maximum is None else f"in [{minimum}, {maximum}]"
            raise argparse.ArgumentTypeError(f"expected an integer {span}{'; ' + reason if reason else ''}, "
                                             f"got {text!r}")
        return v
    parse.__name__ = "integer"
    return parse


positive_int = int_at_least(1)
nonnegative_int = int_at_least(0)


def nonempty_str(text: str) -> str:
    """A string that is not empty or blank."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"expected a non-empty value, got {text!r}")
    return text


def quantity(name: str) -> Callable[[str], float | int]:
    """The argparse type of the physical quantity ``name`` of ``featherstar.design.ranges.RANGES``:
    a finite number in its range, refused with the range's reason."""
    rng: Range = RANGES[name]

    def parse(text: str) -> float | int:
        v: float | int = _integer(text) if rng.integer else finite_float(text)
        try:
            return rng.check(v)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    parse.__name__ = name
    return parse


def add_max_steps(p: argparse.ArgumentParser) -> None:
    """Add ``--max-steps N``: the work limit a run's estimate is checked against before it starts
    (``featherstar.work``)."""
    from featherstar.work import DEFAULT_MAX_STEPS

    p.add_argument("--max-steps", type=positive_int, default=DEFAULT_MAX_STEPS, metavar="N",
                   help=f"refuse a run estimated to take more integration steps (of a 10-element feather) than "
                        f"this (default {DEFAULT_MAX_STEPS:.0e}, a few minutes on one core); raise it for a longer run")
