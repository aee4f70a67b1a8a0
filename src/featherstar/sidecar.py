"""A forked helper process that imports ahead while this process simulates, then runs a command's
last step.

A command that ends with work needing libraries it has not yet imported (the sweep's outputs:
xarray, dask's array module where dask is installed, h5netcdf, matplotlib, about 1.5 s of imports
on a 2-core machine) starts a :class:`Sidecar` first. The helper imports them (its ``prepare``
steps) on the core that this process leaves idle while it starts up (numba's import and cache
load, the work estimate: one core), and :meth:`Sidecar.call` then runs the last step there, with
everything imported. Nothing is shared but what the call's arguments and result carry (pickled).

The fork happens before this process starts any thread (numba's, a progress bar's), so the child
is a plain copy; it never runs a numba kernel. Where fork is unsafe or pointless (not Linux, one
core: :func:`sidecar_useful`) a command calls its step in-process instead, with the same result.

Failures: an exception raised by the call is raised again here (a full disk's ``OutputError``
keeps its type and message, so the CLI exits 2 as before); a helper that died (killed, out of
memory) raises :class:`SidecarError` naming its exit code; a helper that died before the call,
or a ``prepare`` step that fails, costs only the head start (the call then runs here, or imports
what it needs there). Ctrl-C: the helper ignores SIGINT. On leaving the context (an error, Ctrl-C)
this process ends a helper it never called (it only imported) and waits for one it called, which
finishes its step (every write is atomic) and exits: no half-written output is left.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import pickle
import signal
import sys
import threading
from typing import Any, Callable, Sequence

from featherstar.errors import FeatherstarError

log = logging.getLogger(__name__)


class SidecarError(FeatherstarError, RuntimeError):
    """The helper process died while it ran the call."""


def sidecar_useful() -> bool:
    """Whether a helper process can speed a command up here: Linux, whose fork is safe for a
    process without threads (one with Python threads, a test runner's or a notebook's, may hold a
    lock the child would wait on for ever), and at least 2 cores this process may use."""
    if not sys.platform.startswith("linux") or "fork" not in multiprocessing.get_all_start_methods():
        return False
    if threading.active_count() > 1:
        return False
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return cores >= 2


def _serve(conn, prepare: Sequence[Callable[[], object]]) -> None:
    """The helper: run the ``prepare`` steps until a call arrives, then the call; send its result."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for step in prepare:
        if conn.poll():  # the call came before the head start ended: it imports the rest itself
            break
        try:
            step()
        except Exception:  # the call imports again and raises the real error where it matters
            log.debug("sidecar: preparing step %s failed", getattr(step, "__name__", step), exc_info=True)
    try:
        fn, args, kwargs = conn.recv()
    except (EOFError, OSError):  # the parent left before calling (an error or Ctrl-C there)
        return
    log.debug("sidecar: process %d runs %s", os.getpid(), getattr(fn, "__qualname__", fn))
    try:
        reply: tuple[bool, Any] = (True, fn(*args, **kwargs))
    except BaseException as exc:  # noqa: BLE001 - every failure goes back to the caller
        log.debug("sidecar: the call raised", exc_info=True)
        reply = (False, exc)
    try:
        conn.send(reply)
    except (pickle.PicklingError, TypeError, AttributeError) as exc:  # an unpicklable result or exception
        conn.send((False, SidecarError(f"the helper's {'result' if reply[0] else 'error'} could not be sent "
                                       f"back ({exc}); it was: {reply[1]!r}")))
    except (BrokenPipeError, OSError):  # the parent left meanwhile
        pass


class Sidecar:
    """A forked helper process that runs ``prepare`` (imports, in order) at once and then one call.

    Use as a context manager, started before this process starts any thread::

        with Sidecar([import_outputs]) as helper:
            ...  # this process's own work
            result = helper.call(write_outputs, study, folder)

    ``call`` raises what the call raised; one call per helper (a second raises RuntimeError).
    """

    def __init__(self, prepare: Sequence[Callable[[], object]]) -> None:
        ctx = multiprocessing.get_context("fork")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_serve, args=(child, tuple(prepare)), name="featherstar-sidecar")
        self._proc.start()
        child.close()
        self._called = False
        log.debug("sidecar: helper process %d started by %d", self._proc.pid, os.getpid())

    def call(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Any:
        """``fn(*args, **kwargs)`` in the helper (``fn`` a module-level function; arguments and
        result pickled); in this process when the helper is gone already."""
        if self._called:
            raise RuntimeError("a Sidecar runs one call; start another for the next")
        self._called = True
        try:
            self._conn.send((fn, args, kwargs))
        except (BrokenPipeError, OSError):
            log.debug("sidecar: the helper is gone (exit code %s); the call runs here", self._proc.exitcode)
            return fn(*args, **kwargs)
        try:
            ok, value = self._conn.recv()
        except (EOFError, OSError) as exc:
            self._proc.join(5.0)
            raise SidecarError(f"the helper process that ran {getattr(fn, '__name__', fn)} died "
                               f"(exit code {self._proc.exitcode})") from exc
        if ok:
            return value
        raise value

    def close(self) -> None:
        """Stop the helper: one that was never called only imported, so it is ended at once; one
        that was called is waited for (interrupted, it finishes its step)."""
        self._conn.close()
        if not self._called:
            self._proc.terminate()
        self._proc.join()

    def __enter__(self) -> "Sidecar":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
