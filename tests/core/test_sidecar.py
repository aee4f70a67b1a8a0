"""``featherstar.sidecar``: a forked helper that prepares (imports) ahead, then runs one call.

Each test forks a real helper. The functions it runs live at module level here, as a command's
step must (they are pickled by name).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from typing import Callable

import pytest

from featherstar import sidecar
from featherstar.paths import OutputError
from featherstar.sidecar import Sidecar, SidecarError
from processes import child_outlives_killed_parent

#: Set by a prepare step, in the process that ran it.
_PREPARED: list[str] = []
#: The file ``_mark_ready`` creates (set by a test before it forks a helper).
_READY_FILE: list[str] = []


def _prepare_a() -> None:
    _PREPARED.append("a")


def _prepare_b() -> None:
    _PREPARED.append("b")


def _mark_ready() -> None:
    with open(_READY_FILE[0], "w"):
        pass


def _wait_until_prepared(tmp_path, monkeypatch) -> Callable[[], None]:
    """A prepare step that marks the end of the head start, and a waiter for it: a call that
    arrives earlier skips the steps left (by design), which these tests do not want."""
    ready = tmp_path / "ready"
    monkeypatch.setattr(sys.modules[__name__], "_READY_FILE", [str(ready)])  # the fork copies it

    def wait() -> None:
        for _ in range(3000):
            if ready.exists():
                return
            threading.Event().wait(0.01)
        raise AssertionError("the helper never finished preparing")

    return wait


def _failing_prepare() -> None:
    raise ImportError("no such library")


def _where(x: int) -> tuple[int, list[str], int]:
    """(the pid that ran the call, the prepare steps it ran first, 2 x)."""
    return os.getpid(), list(_PREPARED), 2 * x


def _full_disk(path: str) -> None:
    raise OutputError(f"cannot write {path}: no space left on device (0 B free)")


def _die() -> None:
    os.kill(os.getpid(), signal.SIGKILL)


def _unpicklable() -> object:
    return threading.Lock()


def _sleep_long() -> None:
    threading.Event().wait(600)


def test_the_call_runs_in_the_helper_after_its_prepare_steps(tmp_path, monkeypatch):
    wait = _wait_until_prepared(tmp_path, monkeypatch)
    with Sidecar([_prepare_a, _prepare_b, _mark_ready]) as helper:
        wait()
        pid, prepared, value = helper.call(_where, 21)
    assert pid != os.getpid()
    assert prepared == ["a", "b"]  # in order, before the call, in the same process
    assert value == 42
    assert _PREPARED == []  # nothing ran here


def test_a_failing_prepare_step_costs_only_the_head_start(tmp_path, monkeypatch):
    wait = _wait_until_prepared(tmp_path, monkeypatch)
    with Sidecar([_failing_prepare, _prepare_a, _mark_ready]) as helper:
        wait()
        pid, prepared, _ = helper.call(_where, 1)
    assert pid != os.getpid() and prepared == ["a"]


def test_the_calls_error_is_raised_here_with_its_type_and_message():
    with Sidecar([]) as helper:
        with pytest.raises(OutputError, match="no space left on device") as info:
            helper.call(_full_disk, "/data/sweep.nc")
    assert isinstance(info.value, OSError)  # the CLI's exit 2 for a full disk still applies


def test_a_helper_that_dies_during_the_call_raises_naming_its_exit_code():
    with Sidecar([]) as helper:
        with pytest.raises(SidecarError, match=rf"_die died \(exit code -{int(signal.SIGKILL)}\)"):
            helper.call(_die)


def test_a_helper_gone_before_the_call_leaves_the_call_to_this_process():
    helper = Sidecar([])
    helper._proc.kill()
    helper._proc.join()
    try:
        pid, _, value = helper.call(_where, 3)
    finally:
        helper.close()
    assert (pid, value) == (os.getpid(), 6)


def test_an_unpicklable_result_is_an_error_naming_it():
    with Sidecar([]) as helper:
        with pytest.raises(SidecarError, match="result could not be sent back"):
            helper.call(_unpicklable)


def test_one_call_per_helper():
    with Sidecar([]) as helper:
        helper.call(_where, 1)
        with pytest.raises(RuntimeError, match="one call"):
            helper.call(_where, 2)


def test_leaving_without_a_call_ends_a_helper_still_preparing():
    helper = Sidecar([_sleep_long])
    helper.close()  # returns although the step would wait 600 s: the helper only prepared, so it is ended
    assert helper._proc.exitcode == -signal.SIGTERM


def _ignores_sigint(pid: int) -> bool:
    with open(f"/proc/{pid}/status") as f:
        mask = next(int(line.split()[1], 16) for line in f if line.startswith("SigIgn:"))
    return bool(mask >> (signal.SIGINT - 1) & 1)


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="reads the helper's signal mask in /proc")
def test_a_called_helper_ignores_ctrl_c_and_finishes():
    with Sidecar([]) as helper:
        for _ in range(1000):  # the helper ignores SIGINT as its first step; wait for it (fork to there)
            if _ignores_sigint(helper._proc.pid):
                break
            threading.Event().wait(0.01)
        os.kill(helper._proc.pid, signal.SIGINT)  # what the terminal sends the whole process group
        assert helper.call(_where, 5)[2] == 10


def test_useful_only_on_linux_with_two_cores_and_no_threads(monkeypatch):
    monkeypatch.setattr(sidecar.sys, "platform", "linux")
    monkeypatch.setattr(sidecar.os, "sched_getaffinity", lambda pid: {0, 1}, raising=False)
    monkeypatch.setattr(sidecar.threading, "active_count", lambda: 1)
    assert sidecar.sidecar_useful()
    monkeypatch.setattr(sidecar.os, "sched_getaffinity", lambda pid: {0}, raising=False)
    assert not sidecar.sidecar_useful()
    monkeypatch.setattr(sidecar.os, "sched_getaffinity", lambda pid: {0, 1}, raising=False)
    monkeypatch.setattr(sidecar.threading, "active_count", lambda: 2)  # a test runner's or notebook's thread
    assert not sidecar.sidecar_useful()
    monkeypatch.setattr(sidecar.threading, "active_count", lambda: 1)
    monkeypatch.setattr(sidecar.sys, "platform", "darwin")
    assert not sidecar.sidecar_useful()


def _raise_value_error() -> None:
    raise ValueError("width_mm must be > 0, got -3")


def _die_leaving_a_child(release: str) -> None:
    """Fork a grandchild that holds the helper's end of the pipe until ``release`` exists, then die."""
    import multiprocessing

    def hold() -> None:
        for _ in range(1200):
            if os.path.exists(release):
                return
            threading.Event().wait(0.05)

    multiprocessing.get_context("fork").Process(target=hold, daemon=False).start()
    os.kill(os.getpid(), signal.SIGKILL)


_PARENT_DIES = """
import sys, threading
from featherstar.sidecar import Sidecar
helper = Sidecar([])
print(helper._proc.pid, flush=True)
threading.Event().wait(600)
"""


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="watches the helper in /proc")
def test_a_helper_whose_parent_is_killed_exits_instead_of_waiting_for_ever():
    helper, outlived = child_outlives_killed_parent(_PARENT_DIES)
    assert not outlived, f"helper {helper} outlived its killed parent"


def test_arguments_that_cannot_be_pickled_run_the_call_here():
    with Sidecar([]) as helper:
        assert helper.call(_lock_owner_pid, threading.Lock()) == os.getpid()
        assert helper._proc.is_alive()  # never called: it is ended on leaving, not waited for
    assert helper._proc.exitcode == -signal.SIGTERM


def _lock_owner_pid(lock) -> int:
    with lock:
        return os.getpid()


def test_the_helpers_traceback_is_the_cause_of_its_error():
    with Sidecar([]) as helper:
        with pytest.raises(ValueError, match="width_mm must be > 0") as info:
            helper.call(_raise_value_error)
    cause = info.value.__cause__
    assert isinstance(cause, sidecar.RemoteTraceback) and "_raise_value_error" in str(cause)


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="watches the processes in /proc")
def test_a_helper_killed_while_its_child_holds_the_pipe_raises_instead_of_hanging(tmp_path):
    release = tmp_path / "release"
    try:
        with Sidecar([]) as helper:
            with pytest.raises(SidecarError, match=rf"died \(exit code -{int(signal.SIGKILL)}\)"):
                helper.call(_die_leaving_a_child, str(release))
    finally:
        release.touch()


_ORPHAN = """
import multiprocessing, os, threading
from featherstar.sidecar import end_with_parent

def work(parent):
    end_with_parent(parent)
    threading.Event().wait(600)

child = multiprocessing.get_context("fork").Process(target=work, args=(os.getpid(),))
child.start()
print(child.pid, flush=True)
threading.Event().wait(600)
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_a_worker_ends_with_its_killed_parent():
    worker, outlived = child_outlives_killed_parent(_ORPHAN)
    assert not outlived, f"worker {worker} outlived its killed parent"


def test_a_fork_that_fails_leaves_the_step_to_this_process(monkeypatch):
    import multiprocessing

    def no_fork(self):
        raise BlockingIOError(11, "Resource temporarily unavailable")

    monkeypatch.setattr(multiprocessing.get_context("fork").Process, "start", no_fork)
    assert sidecar.start_sidecar([]) is None


def test_a_call_the_helper_cannot_read_is_an_error_naming_why():
    with Sidecar([]) as helper:
        module = sys.modules[__name__]
        module._born_after_the_fork = _born_after_the_fork_template  # the helper's copy lacks it
        try:
            with pytest.raises(SidecarError, match="could not read the call"):
                helper.call(module._born_after_the_fork)
        finally:
            del module._born_after_the_fork


def _born_after_the_fork_template() -> int:
    return 1


_born_after_the_fork_template.__qualname__ = _born_after_the_fork_template.__name__ = "_born_after_the_fork"
