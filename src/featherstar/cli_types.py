"""argparse value types shared by every command-line module: bad values are refused at parsing.

Each type turns one command-line string into a checked value or raises
``argparse.ArgumentTypeError``; argparse then prints ``argument --width-mm: ...`` (the option
named) and exits 2 before any work starts. A quantity's physical range comes from
``featherstar.design.quantities`` (``quantity("width_mm")``), so a CLI flag, a config file and the
library refuse the same values with the same reason.

The lowest floor beside ``errors`` and ``io``: imports nothing heavy (``--help`` stays fast).
"""

from __future__ import annotations

import argparse
import math
from typing import Callable

from featherstar.design.quantities import RANGES, Range

def _number(text: str) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def numbers(text: str, flag: str, n: int, names: str = "", within: str | None = None) -> tuple[float, ...]:
    """``"1,2,3"`` -> (1.0, 2.0, 3.0): ``n`` finite comma-separated numbers for ``flag``, else
    ValueError naming the flag, the count, what they are (``names``, e.g. "U,V (the root's pixel)")
    and the text; ``within``: the quantity (``featherstar.design.quantities.RANGES``) whose
    physical range each must lie in. The one parser of comma-separated numbers on the command line."""
    try:
        vals = tuple(float(v) for v in str(text).split(","))
    except ValueError:
        vals = ()
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise ValueError(f"{flag} needs {n} finite comma-separated numbers{' ' + names if names else ''}, "
                         f"got {text!r}")
    if within is not None:
        for v in vals:
            RANGES[within].check(v, f"{flag} {text!r}")
    return vals


def start_values(text: str, flag: str, bounds: dict[str, tuple[float, float]]) -> tuple[float, ...]:
    """``"1.3,0.9"`` -> one start value per fit parameter of ``bounds`` (name -> (low, high), in
    its order), each inside its bounds: ValueError naming the flag, the text, the parameter, its
    value and the bounds (a fit would clamp a start outside them without a word)."""
    names = list(bounds)
    vals = numbers(text, flag, len(names), f"({', '.join(names)})")
    for name, v in zip(names, vals):
        low, high = bounds[name]
        if not low <= v <= high:
            raise ValueError(f"{flag} {text!r}: {name} {v:g} is outside the fit's bounds [{low:g}, {high:g}]")
    return vals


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


def _integer(text: str, span: str = "") -> int:
    """``text`` as an int; refused naming ``span`` (e.g. "in [1, 100]") for "1e20" or "1.5"."""
    try:
        return int(text)
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"expected an integer{' ' + span if span else ''} (whole digits, "
                                         f"not 1e20 or 1.5), got {text!r}") from None


def int_at_least(minimum: int, maximum: int | None = None, reason: str = "") -> Callable[[str], int]:
    """An integer in [minimum, maximum] (no upper bound when ``maximum`` is None)."""
    span = f">= {minimum}" if maximum is None else f"in [{minimum}, {maximum}]"

    def parse(text: str) -> int:
        v = _integer(text, span)
        if v < minimum or (maximum is not None and v > maximum):
            raise argparse.ArgumentTypeError(f"expected an integer {span}{'; ' + reason if reason else ''}, "
                                             f"got {text!r}")
        return v
    parse.__name__ = "integer"
    parse.bounds = (minimum, math.inf if maximum is None else maximum, True, False)  # type: ignore[attr-defined]
    return parse


positive_int = int_at_least(1)
nonnegative_int = int_at_least(0)


def nonempty_str(text: str) -> str:
    """A string that is not empty or blank."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"expected a non-empty value, got {text!r}")
    return text


def quantity(name: str) -> Callable[[str], float | int]:
    """The argparse type of the physical quantity ``name`` of ``featherstar.design.quantities.RANGES``:
    a finite number in its range, refused with the range's reason."""
    rng: Range = RANGES[name]

    def parse(text: str) -> float | int:
        v: float | int = _integer(text, f"in [{rng.low:g}, {rng.high:g}]") if rng.integer else finite_float(text)
        try:
            return rng.check(v)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    parse.__name__ = name
    parse.bounds = (rng.low, rng.high, rng.integer, rng.low_open)  # type: ignore[attr-defined]
    return parse


def add_max_steps(p: argparse.ArgumentParser) -> None:
    """Add ``--max-steps N``: the work limit a run's estimate is checked against before it starts
    (``featherstar.work``)."""
    from featherstar.work import DEFAULT_MAX_STEPS

    p.add_argument("--max-steps", type=positive_int, default=DEFAULT_MAX_STEPS, metavar="N",
                   help=f"refuse a run estimated to take more integration steps (of a 10-element feather) than "
                        f"this (default {DEFAULT_MAX_STEPS:.0e}, a few minutes on one core); raise it for a longer run")


def input_file(text: str) -> str:
    """The name of an existing regular file (not a folder)."""
    nonempty_str(text)
    import os

    if os.path.isdir(text):
        raise argparse.ArgumentTypeError(f"{text!r} is a folder; expected a file")
    if not os.path.isfile(text):
        raise argparse.ArgumentTypeError(f"file {text!r} does not exist")
    return text


def input_path(text: str) -> str:
    """The name of an existing file or folder."""
    nonempty_str(text)
    import os

    if not os.path.exists(text):
        raise argparse.ArgumentTypeError(f"{text!r} does not exist (expected a file or folder)")
    return text


def output_file(*suffixes: str) -> Callable[[str], str]:
    """A file name that can be written (``featherstar.paths.check_output_file``), ending in one of
    ``suffixes`` when any are given."""
    def parse(text: str) -> str:
        from featherstar.paths import check_output_file

        try:
            check_output_file(text, "file", suffixes or None)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc).removeprefix("file ")) from None
        return text
    parse.__name__ = "output file"
    return parse


def output_dir(text: str) -> str:
    """A folder that exists and is writable, or can be created (``featherstar.paths.check_output_dir``)."""
    from featherstar.paths import check_output_dir

    try:
        check_output_dir(text, "folder")
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("folder ")) from None
    return text
