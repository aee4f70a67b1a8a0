"""A writable place for numba's compiled-kernel cache, chosen before numba is imported.

numba caches ``@njit(cache=True)`` kernels beside their source (``__pycache__``) or, when that
is read-only, in the user's cache folder (``~/.cache/numba``); with both read-only (an installed
package run by a user whose HOME is read-only) its cache locator raises at import and every
command crashes. ``ensure_cache_dir`` (called by ``featherstar/__init__``) then points
``NUMBA_CACHE_DIR`` at a private folder under the temporary directory and logs a warning; when
even that cannot be made it logs which three places it tried (numba then raises its own error).
A ``NUMBA_CACHE_DIR`` set by the user is left alone.

numba checks a cached kernel against its own source file only: a kernel in ``feather/kernel.py``
that inlines ``feather/chain.py`` keeps its stale machine code after ``chain.py`` changes (an
edited checkout, an upgrade over an old cache), and silently runs the old physics.
``drop_stale_kernels`` (also called at import) therefore keeps a SHA-256 of every compiled
module's source beside the cache and deletes the package's cached kernels when it changes.
"""

from __future__ import annotations

import hashlib
import logging
import os
import tempfile
from pathlib import Path

log = logging.getLogger(__name__)


def _writable_dir(path: Path) -> bool:
    """``path`` is a writable folder, or could be created as one."""
    for candidate in (path, *path.parents):
        if candidate.exists():
            return candidate.is_dir() and os.access(candidate, os.W_OK | os.X_OK)
    return False


def _user_cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "numba"


def ensure_cache_dir(package_dir: Path | None = None) -> str | None:
    """Set ``NUMBA_CACHE_DIR`` when neither the source tree nor the user cache is writable.

    Returns the folder chosen (None when numba's own choice works or the user set one).
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    package_dir = package_dir or Path(__file__).resolve().parent
    if _writable_dir(package_dir) or _writable_dir(_user_cache_dir()):
        return None
    folder = Path(tempfile.gettempdir()) / f"featherstar-numba-cache-{os.getuid() if hasattr(os, 'getuid') else 0}"
    try:
        folder.mkdir(mode=0o700, exist_ok=True)
        if not os.access(folder, os.W_OK | os.X_OK):
            raise PermissionError(f"{folder} is not writable")
    except OSError as exc:
        log.warning("numba cache: neither %s nor %s nor %s is writable (%s); set NUMBA_CACHE_DIR to a writable folder",
                    package_dir, _user_cache_dir(), folder, exc)
        return None
    os.environ["NUMBA_CACHE_DIR"] = str(folder)
    log.warning("numba cache: %s and %s are read-only; caching compiled kernels in %s",
                package_dir, _user_cache_dir(), folder)
    return str(folder)


#: The stamp of the compiled modules' sources, kept in the cache's root.
STAMP_NAME = "featherstar-kernels.sha256"


def kernel_sources(package_dir: Path) -> list[Path]:
    """The package's modules that numba compiles (their text holds ``njit``), sorted."""
    return sorted(p for p in package_dir.rglob("*.py") if "njit" in p.read_text(encoding="utf-8"))


def sources_stamp(package_dir: Path) -> str:
    """SHA-256 over the compiled modules' relative paths and contents."""
    digest = hashlib.sha256()
    for path in kernel_sources(package_dir):
        digest.update(path.relative_to(package_dir).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def _cache_roots(package_dir: Path) -> list[Path]:
    """Where this process's numba caches the package's kernels, and so what its stamp vouches
    for: ``NUMBA_CACHE_DIR`` alone when it is set (numba then reads nothing else), else beside the
    sources and below the user's cache folder (numba's fallback; it mirrors the sources' path).

    A process run with its own ``NUMBA_CACHE_DIR`` (a fresh one, as ``bench_first_run`` and the
    tests' subprocesses use) so leaves the kernels beside the sources alone; it deleted them
    before, so the next command there compiled again (30 s for the sweep's lanes)."""
    chosen = os.environ.get("NUMBA_CACHE_DIR")
    if chosen:
        return [Path(chosen)]
    return [package_dir, _user_cache_dir()]


def drop_stale_kernels(package_dir: Path | None = None) -> int:
    """Delete the package's cached kernels when a compiled module's source changed since they
    were cached; returns how many files went (0 when the stamp matches or nothing can be written)."""
    package_dir = package_dir or Path(__file__).resolve().parent
    cache = Path(os.environ["NUMBA_CACHE_DIR"]) if os.environ.get("NUMBA_CACHE_DIR") else package_dir / "__pycache__"
    stamp_file = cache / STAMP_NAME
    try:
        # The files' sizes and times first (a few ms): their contents are hashed only when those moved.
        files = sorted((p.relative_to(package_dir).as_posix(), p.stat()) for p in package_dir.rglob("*.py"))
        quick = hashlib.sha256(repr([(name, st.st_mtime_ns, st.st_size) for name, st in files]).encode()).hexdigest()
        kept = stamp_file.read_text(encoding="ascii").split() if stamp_file.is_file() else []
        if kept[:1] == [quick]:
            return 0
        stamp = sources_stamp(package_dir)
        if kept[1:2] == [stamp]:
            _write_stamp(stamp_file, quick, stamp)
            return 0
        removed = 0
        for root in _cache_roots(package_dir):
            pattern = "**/__pycache__/*.nb[ic]" if root == package_dir else f"**/{package_dir.name}/**/*.nb[ic]"
            for path in root.glob(pattern) if root.is_dir() else ():
                path.unlink(missing_ok=True)
                removed += 1
        _write_stamp(stamp_file, quick, stamp)
    except OSError as exc:  # a read-only install: numba's own checks are all that is left
        log.debug("numba cache: cannot check the kernels' stamp (%s)", exc)
        return 0
    if removed:
        log.info("numba cache: the compiled modules changed; removed %d stale cache files", removed)
    return removed


def _write_stamp(stamp_file: Path, quick: str, stamp: str) -> None:
    stamp_file.parent.mkdir(parents=True, exist_ok=True)
    partial = stamp_file.with_name(f"{STAMP_NAME}.{os.getpid()}.tmp")
    partial.write_text(f"{quick}\n{stamp}\n", encoding="ascii")
    os.replace(partial, stamp_file)
