"""Say on the log (stderr, in the CLI) when a compiled kernel is about to be compiled.

numba compiles a ``cache=True`` kernel on its first call after install or after its source
changed (the feather kernel: about 25 s on a 2-core machine) and later loads it from the cache in
well under a second. ``announce_compile(dispatcher, what)`` wraps that first call: when numba's
cache holds no entry for the kernel's current source it logs an INFO message before and the
time taken after, so no user waits in silence; ``featherstar warmup`` compiles everything once.
"""

from __future__ import annotations

import contextlib
import logging
import time
from typing import Iterator

log = logging.getLogger(__name__)


def is_cached(dispatcher) -> bool:
    """True when ``dispatcher`` is compiled in this process or numba's cache has an entry for its
    current source (numba's cache index is keyed by the source file's time stamp and size)."""
    if dispatcher.signatures:
        return True
    try:
        # numba's own cache object; a missing or stale index loads as empty.
        return bool(dispatcher._cache._cache_file._load_index())
    except Exception:  # noqa: BLE001 - private numba API: unknown means "say so"
        return False


@contextlib.contextmanager
def announce_compile(dispatcher, what: str) -> Iterator[None]:
    """Context around the first call of ``dispatcher`` that logs its compilation, if any."""
    if is_cached(dispatcher):
        yield
        return
    log.info("compiling %s (first run after install or update, about 30 s once; "
             "`featherstar warmup` does it ahead)...", what)
    t0 = time.perf_counter()
    yield
    log.info("compiled %s in %.1f s", what, time.perf_counter() - t0)
