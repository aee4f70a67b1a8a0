"""Run a sweep's chunks on a Dask distributed cluster.

Each chunk is one task (``simulate_chunk``, a plain function of picklable inputs); on a worker
the batched kernel uses that worker's threads. At most ``in_flight`` chunks are submitted at a
time, so a 100,000-design grid never sits in the scheduler's memory at once; each result is
stored as soon as it arrives (in this process: only the client writes the store). A chunk travels
as scattered data beside its task (Dask's message logs then hold its key, not its designs); if
that data is lost with a worker, the chunk is sent once more inside its task.
Workers need featherstar installed (same version: the model version is in every key).
"""

from __future__ import annotations

import logging
from concurrent.futures import CancelledError  # what a Dask future raises when its input is gone
from typing import Callable, Iterable

from featherstar.feather import SimulationOptions
from featherstar.sweep.execute import Task, simulate_chunk

log = logging.getLogger(__name__)

#: Chunks submitted per worker before waiting for results.
CHUNKS_PER_WORKER = 2


def simulate_on_worker(tasks: list[Task], options: SimulationOptions) -> list[dict]:
    """simulate_chunk with numba limited to this Dask worker's threads, so that several
    workers on one node do not each start a thread per core."""
    import numba
    from distributed import get_worker

    most = numba.config.NUMBA_NUM_THREADS  # type: ignore[attr-defined]  # set at import from the environment
    try:
        threads = get_worker().state.nthreads
    except (ValueError, AttributeError):  # not inside a worker
        threads = most
    numba.set_num_threads(max(1, min(threads, most)))
    return simulate_chunk(tasks, options)


#: Address schemes a Dask scheduler listens on (``distributed.comm``) that a host:port follows.
SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")


def parse_scheduler(address: str) -> tuple[str, str, int]:
    """``tcp://host:8786`` (or ``host:8786``) -> (scheme, host, port); ValueError naming the address."""
    text = address.strip()
    scheme, sep, rest = text.partition("://")
    if not sep:
        scheme, rest = "tcp", text
    host, colon, port_text = rest.rstrip("/").rpartition(":")
    host = host.strip("[]")
    try:
        port = int(port_text)
    except ValueError:
        port = -1
    if scheme not in SCHEMES or not colon or not host or not 0 < port < 65536:
        raise ValueError(f"--scheduler {address!r} is not a Dask scheduler address; expected "
                         f"SCHEME://HOST:PORT with SCHEME one of {', '.join(SCHEMES)} (e.g. tcp://10.0.0.5:8786)")
    return scheme, host, port


def check_scheduler(address: str, timeout: float = 10.0) -> None:
    """Refuse a malformed address, and one where nothing accepts a connection within ``timeout`` [s],
    before any work starts (ValueError naming the address)."""
    import socket

    _, host, port = parse_scheduler(address)
    import distributed  # noqa: F401  (a missing [cluster] extra is named before the connection is tried)

    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except OSError as exc:
        raise ValueError(f"--scheduler {address!r}: nothing answers at {host}:{port} within {timeout:g} s "
                         f"({exc}); is the scheduler running?") from None


def run_distributed(chunks: Iterable[tuple[list[Task], SimulationOptions]], scheduler: str,
                    finish: Callable[[list[dict]], None], timeout: float = 10.0) -> None:
    """Submit ``chunks`` to the cluster at ``scheduler``; call ``finish(rows)`` for each result.

    ``timeout`` [s]: how long to wait for the scheduler to answer (a malformed address or one
    where nothing listens is refused at once by ``check_scheduler``).
    """
    check_scheduler(scheduler, timeout)
    from distributed import Client, as_completed

    try:
        client = Client(scheduler, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ValueError(f"cannot reach the Dask scheduler at {scheduler!r} within {timeout:g} s: {exc}") from None
    chunk_of: dict = {}  # future in flight -> its chunk (to send again if its scattered data is lost)
    try:
        workers = max(1, len(client.scheduler_info().get("workers", {})))
        in_flight = CHUNKS_PER_WORKER * workers
        log.info("dask: %d workers at %s, %d chunks in flight", workers, scheduler, in_flight)
        it = iter(chunks)

        def submit(tasks: list[Task], opts: SimulationOptions, embedded: bool = False) -> None:
            if embedded:
                fut = client.submit(simulate_on_worker, tasks, opts, pure=False)
            else:
                # The chunk travels as scattered data, not inside its task: Dask keeps the last
                # messages of every stream (distributed.admin.low-level-log-length, 1000 each), and
                # a chunk inside its compute-task message stayed there after it ran (1.5 kB per
                # design, one such log per worker: the memory grew with the number of designs).
                data, options = client.scatter([tasks, opts], hash=False)
                fut = client.submit(simulate_on_worker, data, options, pure=False)
            chunk_of[fut] = (tasks, opts, embedded)
            queue.add(fut)

        def submit_next() -> bool:
            for tasks, opts in it:
                submit(tasks, opts)
                return True
            return False

        queue = as_completed(loop=client.loop)
        for _ in range(in_flight):
            if not submit_next():
                break
        for fut in queue:
            tasks, opts, embedded = chunk_of.pop(fut)
            try:
                rows = fut.result()
            except CancelledError:
                if embedded:
                    raise
                # Scattered data cannot be recomputed: a worker that died holding a chunk loses it.
                # Send that chunk once more inside its task, which Dask reruns elsewhere itself.
                log.warning("dask: a chunk of %d designs lost its data (a worker left?); sending it again",
                            len(tasks))
                submit(tasks, opts, embedded=True)
                continue
            finish(rows)
            submit_next()
    except BaseException:
        for fut in chunk_of:
            fut.cancel()
        raise
    finally:
        client.close()
