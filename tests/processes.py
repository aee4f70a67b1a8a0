"""Watching processes in tests (Linux ``/proc``): has one exited, did a parent's death end its child."""

from __future__ import annotations

import subprocess
import sys
import time


def gone(pid: int) -> bool:
    """The process ``pid`` has exited (no such process, or a zombie no one has reaped yet)."""
    try:
        with open(f"/proc/{pid}/status") as f:
            return next(line.split()[1] for line in f if line.startswith("State:")) == "Z"
    except FileNotFoundError:
        return True


def wait_gone(pid: int, seconds: float = 60.0) -> bool:
    """Whether ``pid`` exits within ``seconds`` (checked every 50 ms)."""
    for _ in range(int(seconds / 0.05)):
        if gone(pid):
            return True
        time.sleep(0.05)
    return gone(pid)


def child_outlives_killed_parent(script: str) -> tuple[int, bool]:
    """Run ``script`` (Python that prints the pid of a child it started, then waits), kill it
    with SIGKILL once the pid is printed, and return (that pid, whether it outlived its parent
    by a minute)."""
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        pid = int(proc.stdout.readline())  # type: ignore[union-attr]
        assert not gone(pid), f"child {pid} ended before its parent was killed"
    finally:
        proc.kill()
        proc.wait()
    return pid, not wait_gone(pid)
