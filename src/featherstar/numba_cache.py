"""A writable place for numba's compiled-kernel cache, chosen before numba is imported.

numba caches ``@njit(cache=True)`` kernels beside their source (``__pycache__``) or, when that
is read-only, in the user's cache folder (``~/.cache/numba``); with both read-only (an installed
package run by a user whose HOME is read-only) its cache locator raises at import and every
command crashes. ``ensure_cache_dir`` (called by ``featherstar/__init__``) then points
``NUMBA_CACHE_DIR`` at a private folder under the temporary directory and logs a warning; when
even that cannot be made it logs which three places it tried (numba then raises its own error).
A ``NUMBA_CACHE_DIR`` set by the user is left alone.
"""

from __future__ import annotations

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
