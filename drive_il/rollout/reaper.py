"""A watchdog that kills what a killed job leaves behind: every process descended from it.

Pool workers die with their parent on their own (:func:`~drive_il.rollout.executors.die_with_parent`),
but a local Ray's agents do not: after a kill -9 of the driver, Ray's head processes and actors
went, and ``ray::DashboardAgent`` and ``ray::RuntimeEnvAgent`` stayed under PID 1 (measured, Ray
2.60, still there after 45 s). The reaper runs as its own small process (``python -m
drive_il.rollout.reaper PID``), records the watched process's descendants twice a second from
``/proc``, and once that process is gone SIGKILLs every recorded descendant that is still the same
process (same start time, so a reused PID is never hit). Linux only; elsewhere it is not started.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

POLL_S = 0.5


def _stat(pid: int) -> tuple[int, int] | None:
    """``(parent pid, start time in clock ticks)`` of a live process, from ``/proc/PID/stat``."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None
    return (int(fields[1]), int(fields[19])) if fields[0] not in ("Z", "X") else None


def descendants(root: int) -> dict[int, int]:
    """Every live descendant of ``root``: pid -> start time."""
    children: dict[int, list[int]] = {}
    starts: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit() and (stat := _stat(int(entry))) is not None:
            children.setdefault(stat[0], []).append(int(entry))
            starts[int(entry)] = stat[1]
    found, todo = {}, [root]
    while todo:
        for child in children.get(todo.pop(), []):
            if child not in found:
                found[child] = starts[child]
                todo.append(child)
    return found


def watch(pid: int) -> None:
    """Until ``pid`` dies, remember its descendants; then kill those still running."""
    start = (_stat(pid) or (0, 0))[1]
    seen: dict[int, int] = {}
    while (stat := _stat(pid)) is not None and stat[1] == start:
        seen.update(descendants(pid))
        seen.pop(os.getpid(), None)
        time.sleep(POLL_S)
    for child, child_start in seen.items():
        if (stat := _stat(child)) is not None and stat[1] == child_start:
            with contextlib.suppress(OSError):
                os.kill(child, signal.SIGKILL)


def start_reaper() -> subprocess.Popen | None:
    """Watch this process from a detached child (None off Linux); it ends by itself after this process."""
    if not sys.platform.startswith("linux"):
        return None
    return subprocess.Popen(
        [sys.executable, "-m", "drive_il.rollout.reaper", str(os.getpid())],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # not in the job's process group: a Ctrl-C must not stop the watch
    )


if __name__ == "__main__":
    watch(int(sys.argv[1]))
