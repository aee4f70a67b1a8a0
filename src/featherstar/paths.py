"""Output paths checked before any work starts, and write failures turned into clear errors.

``check_output_file`` and ``check_output_dir`` are called first by every command that writes, so
an hour of simulation is never lost at the write: they refuse (ValueError naming the option and
the value) an empty path, a directory where a file is expected (or the reverse), a parent that
is a file or cannot be created, a folder without write permission, and an extension the writer
cannot honour. They create nothing. ``OutputError`` is what a write that fails anyway (disk
full, file too large) becomes, naming the file and the free space; ``featherstar.cli`` prints it
and exits 2. SQLite's own report of a full disk (``sqlite3.OperationalError`` with
``sqlite_errorname`` SQLITE_FULL, "database or disk is full") counts as one too
(``featherstar.sweep.store`` turns its failed writes into OutputError).
"""

from __future__ import annotations

import errno
import os
import shutil
from pathlib import Path
from typing import Iterable

from featherstar.errors import FeatherstarError

#: errno values of a full disk or an exceeded file-size limit (``ulimit -f``).
NO_SPACE_ERRNOS = (errno.ENOSPC, errno.EFBIG, errno.EDQUOT)


class OutputError(FeatherstarError, OSError):
    """An output could not be written (disk full, file too large, I/O error)."""


def _nearest_existing(path: Path) -> Path:
    for candidate in (path, *path.parents):
        if os.path.lexists(candidate):
            return candidate
    return Path(".")


def _check_creatable(path: Path, option: str, text: str) -> None:
    """``path`` (not existing) can be created: its nearest existing ancestor is a writable folder."""
    ancestor = _nearest_existing(path.absolute().parent)
    if not ancestor.is_dir():
        raise ValueError(f"{option} {text!r} cannot be created: {str(ancestor)!r} is a file, not a folder")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise ValueError(f"{option} {text!r} cannot be created: folder {str(ancestor)!r} is not writable")


def check_output_file(path: str | os.PathLike | None, option: str = "--out",
                      suffixes: Iterable[str] | None = None) -> Path | None:
    """Return ``Path(path)`` after checking that a file can be written there (None passes through).

    Args:
        path: the file the command will write.
        option: the command-line option that gave it (named in the error).
        suffixes: extensions the writer honours (e.g. ``(".nc",)``), lower case; None: any.
    Raises:
        ValueError: empty path, an unusable extension, a directory, or an uncreatable/unwritable place.
    """
    if path is None:
        return None
    text = os.fspath(path)
    if not text.strip():
        raise ValueError(f"{option} must name a file, got an empty string")
    p = Path(text)
    if suffixes is not None:
        allowed = tuple(s.lower() for s in suffixes)
        if p.suffix.lower() not in allowed:
            raise ValueError(f"{option} {text!r}: this output is written as {' or '.join(allowed)}; "
                             f"give a file name ending in {' or '.join(allowed)}")
    if p.is_dir() or text.endswith(("/", os.sep)):
        raise ValueError(f"{option} {text!r} is a folder; expected a file name")
    if os.path.lexists(p):
        if not os.access(p.absolute().parent, os.W_OK | os.X_OK):
            raise ValueError(f"{option} {text!r} cannot be replaced: its folder is not writable")
        return p
    _check_creatable(p, option, text)
    return p


def check_output_dir(path: str | os.PathLike | None, option: str = "--out") -> Path | None:
    """Return ``Path(path)`` after checking that it is, or can become, a writable folder."""
    if path is None:
        return None
    text = os.fspath(path)
    if not text.strip():
        raise ValueError(f"{option} must name a folder, got an empty string")
    p = Path(text)
    if os.path.lexists(p):
        if not p.is_dir():
            raise ValueError(f"{option} {text!r} exists and is not a folder")
        if not os.access(p, os.W_OK | os.X_OK):
            raise ValueError(f"{option} {text!r} is a folder that is not writable")
        return p
    _check_creatable(p, option, text)
    return p


def free_space(path: str | os.PathLike) -> int | None:
    """Free bytes on the file system holding ``path`` (its nearest existing ancestor); None if unknown."""
    try:
        return shutil.disk_usage(_nearest_existing(Path(path).absolute())).free
    except OSError:
        return None


def is_no_space(exc: BaseException) -> bool:
    """Whether ``exc`` (or an exception it was raised from) is a full disk or a file-size limit."""
    seen = 0
    while exc is not None and seen < 8:
        if isinstance(exc, OSError) and exc.errno in NO_SPACE_ERRNOS:
            return True
        if getattr(exc, "sqlite_errorname", None) == "SQLITE_FULL":  # sqlite3.Error, Python >= 3.11
            return True
        text = str(exc).lower()
        if "no space left" in text or "file too large" in text or "disk is full" in text:
            return True
        exc = exc.__cause__ or exc.__context__  # type: ignore[assignment]
        seen += 1
    return False


def file_size_limit() -> int | None:
    """This process's file-size limit (``ulimit -f``, RLIMIT_FSIZE soft limit) [bytes]; None if unlimited."""
    try:
        import resource
    except ImportError:  # not on POSIX
        return None
    soft = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    return None if soft == resource.RLIM_INFINITY else int(soft)


def output_error(path: str | os.PathLike, exc: BaseException, doing: str = "",
                 kept: str = "nothing was replaced") -> OutputError:
    """The OutputError for a failed write of ``path``: names the file, the cause and the free space.

    Args:
        path: the file that could not be written.
        exc: what the write raised (an OSError, or an sqlite3 error, whose SQLite code is named).
        doing: what was being written, e.g. "storing 32 designs" (appended after "while").
        kept: what is left as it was, for the user (default "nothing was replaced").
    """
    free = free_space(path)
    limit = file_size_limit()
    room = "" if free is None else f"; {free / 1e6:.1f} MB free on its disk"
    if limit is not None:
        room += f"; the file-size limit (ulimit -f) is {limit / 1e6:.3g} MB"
    if is_no_space(exc):
        cause = "the disk is full or the file-size limit was reached"
    else:
        name = getattr(exc, "sqlite_errorname", None)
        cause = f"{exc} ({name})" if name else str(exc)
    during = f" while {doing}" if doing else ""
    return OutputError(f"could not write {os.fspath(path)!r}{during}: {cause}{room}; {kept}")
