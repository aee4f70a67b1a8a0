"""Atomic file writing (a killed process never leaves a half-written file behind) and the readers
of text inputs (TOML, CSV) that name the file and what is wrong with it."""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any, Iterator


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success rename it onto ``path`` atomically.

    Use for writers that want a file name (matplotlib, xarray): write to the yielded path; if the
    block raises, the temporary file is removed and ``path`` is untouched. A write that fails for
    want of space (ENOSPC, EFBIG under ``ulimit -f``) or another OS error becomes
    ``featherstar.paths.OutputError`` naming ``path`` and the free space.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix or ".tmp", dir=path.parent)
    except OSError as exc:
        from featherstar.paths import output_error

        raise output_error(path, exc) from exc
    os.close(fd)
    tmp_path = Path(tmp)
    # mkstemp makes the file private (0600); give the result the permissions open() would.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp_path, 0o666 & ~umask)
    try:
        try:
            yield tmp_path
            with open(tmp_path, "rb") as f:
                os.fsync(f.fileno())
            os.replace(tmp_path, path)
        except Exception as exc:
            from featherstar.paths import OutputError, is_no_space, output_error

            if isinstance(exc, OutputError) or not (is_no_space(exc) or isinstance(exc, OSError)):
                raise
            raise output_error(path, exc) from exc
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` atomically and return the path."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def write_json_atomic(path: str | os.PathLike, obj: Any) -> Path:
    """Write ``obj`` as indented JSON to ``path`` atomically and return the path."""
    return write_text_atomic(path, json.dumps(obj, indent=2, sort_keys=False) + "\n")


def read_toml(path: str | os.PathLike, what: str) -> dict:
    """Parse the TOML file ``path``; ValueError naming ``what`` (e.g. "robot file") and the path
    when it is missing or not valid TOML."""
    import tomllib

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{what} {str(path)!r} does not exist")
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{what} {str(path)!r} is not valid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise ValueError(f"{what} {str(path)!r} is not a text file (expected TOML in UTF-8)") from None


def check_text_file(path: str | os.PathLike, what: str, expected: str) -> None:
    """ValueError naming ``what`` (e.g. "data file"), the path and ``expected`` (e.g. "CSV in
    UTF-8") when ``path`` is empty or not text (a NUL byte or invalid UTF-8 in its first 64 KiB):
    a binary file is named as one, not by the first parser's complaint about its bytes."""
    with open(path, "rb") as f:
        head = f.read(65536)
    if not head.strip():
        raise ValueError(f"{what} {str(path)!r} is empty (expected {expected})")
    try:
        head.decode("utf-8")
    except UnicodeDecodeError as exc:
        bad = exc.start < len(head) - 4      # not a multi-byte character cut at the 64 KiB boundary
    else:
        bad = False
    if bad or b"\0" in head:
        raise ValueError(f"{what} {str(path)!r} is not a text file (expected {expected})")


def read_csv_rows(path: str | os.PathLike, what: str) -> tuple[list[str], list[dict[str, str]]]:
    """(header, rows) of the CSV file ``path``: column names and row keys stripped of spaces;
    ValueError naming ``what`` (e.g. "data file") and the path when it is not UTF-8 text or names
    a column twice (which of the two would be used?)."""
    import csv

    try:
        with open(path, newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            header = [h.strip() for h in (reader.fieldnames or [])]
            twice = sorted({h for h in header if header.count(h) > 1})
            if twice:
                raise ValueError(f"{what} {str(path)!r} names column {twice[0]!r} more than once; give each "
                                 "column once")
            reader.fieldnames = header
            rows = [{(k or "").strip(): v for k, v in row.items()} for row in reader]
    except UnicodeDecodeError:
        raise ValueError(f"{what} {str(path)!r} is not a text file (expected CSV in UTF-8)") from None
    except csv.Error as exc:
        raise ValueError(f"{what} {str(path)!r} is not valid CSV: {exc}") from None
    return header, rows
