"""A forked helper process that imports ahead while this process simulates, then runs a command's
last step.

A command that ends with work needing libraries it has not yet imported (the sweep's outputs:
xarray, h5netcdf, matplotlib, about 1 s of imports on a 2-core machine) starts a :class:`Sidecar`
first. The helper imports them (its ``prepare`` steps) on the core that this process leaves idle
while it starts up (numba's import and cache load, the work estimate: one core), and
:meth:`Sidecar.call` then runs the last step there, with everything imported. Nothing is shared
but what the call's arguments and result carry (pickled).

The fork happens before this process starts any thread (numba's, a progress bar's), so the child
is a plain copy; it never runs a numba kernel. Where fork is unsafe or pointless (not Linux, one
core: :func:`sidecar_useful`) a command calls its step in-process instead, with the same result.

Failures: an exception raised by the call is raised again here, with the helper's traceback as
its cause (a full disk's ``OutputError`` keeps its type and message, so the CLI exits 2 as
before). A helper that dies during the call (killed, out of memory) raises :class:`SidecarError`
naming its exit code; the caller checks that it lives while it waits, since the helper's own
children may hold the pipe open. A helper that died before the call, arguments that cannot be
pickled, a fork that fails (:func:`start_sidecar`) or a ``prepare`` step that fails cost only
the head start: the call then runs here, or imports what it needs there. The helper closes the
parent's end of the pipe, so when this process ends (an error, Ctrl-C, kill -9) before calling,
the helper reads an end of file and exits: it never outlives the command idle. Ctrl-C: the
helper ignores SIGINT. On leaving the context, this process ends a helper it never called, which
has only imported. It waits for one it called, which finishes its step and exits (every write
is atomic), so no half-written output is left.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import pickle
import signal
import sys
import threading
import traceback
from typing import Any, Callable, Sequence

from featherstar.errors import FeatherstarError

log = logging.getLogger(__name__)


class SidecarError(FeatherstarError, RuntimeError):
    """The helper failed as a process: it died during the call (killed, out of memory), or its
    result or error could not be sent back."""


class RemoteTraceback(Exception):
    """The traceback, as text, of an error raised in the helper: the ``__cause__`` of that error
    when it is raised here, so that a bug shows where it happened."""

    def __init__(self, text: str) -> None:
        super().__init__(text)
        self.text = text

    def __str__(self) -> str:
        return self.text


#: How often [s] a caller waiting for the helper checks that it is still alive: a helper killed
#: while its own children (the figure workers) hold the pipe never closes it.
LIVENESS_POLL_S = 0.1


def fork_available() -> bool:
    """Linux with the fork start method: where the package forks helpers and figure workers."""
    return sys.platform.startswith("linux") and "fork" in multiprocessing.get_all_start_methods()


def usable_cores() -> int:
    """The cores this process may run on (its affinity where the platform tells it)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def sidecar_useful() -> bool:
    """Whether a helper process can speed a command up here: Linux, whose fork is safe for a
    process without threads (one with Python threads, a test runner's or a notebook's, may hold a
    lock the child would wait on for ever), and at least 2 cores this process may use."""
    return fork_available() and threading.active_count() == 1 and usable_cores() >= 2


def end_with_parent(parent_pid: int) -> None:
    """Linux: have the kernel end this (forked) process with SIGTERM when its parent, ``parent_pid``,
    dies (``prctl(PR_SET_PDEATHSIG)``), so that a worker never outlives a killed parent, blocked on
    a queue no one will write to; ends it at once when the parent is already gone. Elsewhere a no-op."""
    if not sys.platform.startswith("linux"):
        return
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(1, int(signal.SIGTERM), 0, 0, 0) != 0:  # 1: PR_SET_PDEATHSIG
            log.debug("sidecar: prctl(PR_SET_PDEATHSIG) failed, errno %d", ctypes.get_errno())
    except (OSError, AttributeError):
        log.debug("sidecar: no prctl here", exc_info=True)
        return
    if os.getppid() != parent_pid:  # the parent died before the prctl took effect
        os.kill(os.getpid(), signal.SIGTERM)


def _serve(conn, parent_end, prepare: Sequence[Callable[[], object]]) -> None:
    """The helper: run the ``prepare`` steps until a call arrives, then the call; send its result."""
    parent_end.close()  # only the parent holds its end now: the parent's exit is an end of file here
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for step in prepare:
        if conn.poll():  # the call came before the head start ended: it imports the rest itself
            break
        try:
            step()
        except Exception:  # the call imports again and raises the real error where it matters
            log.debug("sidecar: preparing step %s failed", getattr(step, "__name__", step), exc_info=True)
    try:
        payload = conn.recv_bytes()
    except (EOFError, OSError):  # the parent ended (an error, Ctrl-C, a kill) before or while calling
        return
    try:
        fn, args, kwargs = pickle.loads(payload)
    except Exception as exc:  # noqa: BLE001 - e.g. a function this copy cannot find: say so, do not die
        _reply(conn, (False, SidecarError(f"the helper could not read the call ({exc!r})"), traceback.format_exc()))
        return
    log.debug("sidecar: process %d runs %s", os.getpid(), getattr(fn, "__qualname__", fn))
    try:
        reply: tuple[bool, Any, str | None] = (True, fn(*args, **kwargs), None)
    except BaseException as exc:  # noqa: BLE001 - every failure goes back to the caller
        reply = (False, exc, traceback.format_exc())
    _reply(conn, reply)


def _reply(conn, reply: tuple[bool, Any, str | None]) -> None:
    """Send (ok, result or error, traceback text) to the caller; an unpicklable result or error
    goes as a SidecarError with its text."""
    try:
        data = pickle.dumps(reply)
    except Exception as exc:  # noqa: BLE001 - whatever pickling raises
        what = "result" if reply[0] else "error"
        data = pickle.dumps((False, SidecarError(f"the helper's {what} could not be sent back ({exc!r}); it was: "
                                                 f"{reply[1]!r}"), reply[2]))
    try:
        conn.send_bytes(data)
    except OSError:  # the parent left meanwhile
        pass


class Sidecar:
    """A forked helper process that runs ``prepare`` (imports, in order) at once and then one call.

    Use as a context manager, started before this process starts any thread (``start_sidecar``
    returns None where the fork fails)::

        with Sidecar([import_outputs]) as helper:
            ...  # this process's own work
            result = helper.call(write_outputs, study, folder)

    ``call`` raises what the call raised; one call per helper (a second raises RuntimeError).
    """

    def __init__(self, prepare: Sequence[Callable[[], object]]) -> None:
        ctx = multiprocessing.get_context("fork")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_serve, args=(child, self._conn, tuple(prepare)), name="featherstar-sidecar")
        try:
            self._proc.start()
        except BaseException:  # the fork failed: no pipe end is left open
            self._conn.close()
            raise
        finally:
            child.close()
        self._used = self._called = False
        log.debug("sidecar: helper process %d started by %d", self._proc.pid, os.getpid())

    def call(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Any:
        """``fn(*args, **kwargs)`` in the helper (``fn`` a module-level function; arguments and
        result pickled); in this process when the helper is gone already or the arguments cannot
        be pickled. SidecarError when the helper dies during the call."""
        if self._used:
            raise RuntimeError("a Sidecar runs one call; start another for the next")
        self._used = True
        try:
            payload = pickle.dumps((fn, args, kwargs))
        except Exception as exc:  # noqa: BLE001 - whatever pickling raises, the call can still run here
            log.debug("sidecar: the call cannot be sent (%r); it runs here", exc)
            return fn(*args, **kwargs)
        try:
            self._conn.send_bytes(payload)
        except OSError:
            log.debug("sidecar: the helper is gone (exit code %s); the call runs here", self._proc.exitcode)
            return fn(*args, **kwargs)
        self._called = True
        name = getattr(fn, "__qualname__", fn)
        while not self._conn.poll(LIVENESS_POLL_S):
            if not self._proc.is_alive() and not self._conn.poll(0):
                raise self._died(name)
        try:
            ok, value, remote = pickle.loads(self._conn.recv_bytes())
        except (EOFError, OSError) as exc:
            self._proc.join(5.0)
            raise self._died(name) from exc
        except Exception as exc:  # noqa: BLE001 - a reply that cannot be rebuilt here
            raise SidecarError(f"the helper's reply to {name} could not be read ({exc!r})") from exc
        if ok:
            return value
        if remote:
            value.__cause__ = RemoteTraceback(remote)
        raise value

    def _died(self, name: object) -> SidecarError:
        return SidecarError(f"the helper process that ran {name} died (exit code {self._proc.exitcode})")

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


def start_sidecar(prepare: Sequence[Callable[[], object]]) -> Sidecar | None:
    """A :class:`Sidecar`, or None where the fork fails (no memory or process slots left: the
    command then does its last step itself)."""
    try:
        return Sidecar(prepare)
    except OSError as exc:
        log.debug("sidecar: no helper (%s)", exc)
        return None
