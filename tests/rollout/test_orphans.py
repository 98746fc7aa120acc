"""No orphans: pool workers and a local Ray die with their parent, even when it is killed with SIGKILL."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

POOL = """
import os, time
from drive_il.rollout.executors import ProcessPool
pool = ProcessPool(workers=2)
pids = {pool._pool.submit(os.getpid).result() for _ in range(8)}
print(" ".join(map(str, sorted(pids))), flush=True)
time.sleep(600)
"""


RAY = """
import os, time
from drive_il.rollout.executors import ExecutorKind, open_executor
from drive_il.rollout.reaper import descendants
executor = open_executor(ExecutorKind.RAY, workers=2)
time.sleep(3)  # the agents start after ray.init returns
print(" ".join(map(str, sorted(descendants(os.getpid())))), flush=True)
time.sleep(600)
"""


def alive(pid: int) -> bool:
    """Running (a zombie waiting for its reaper counts as dead)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state not in ("Z", "X")


@pytest.mark.parametrize("script", [POOL, RAY], ids=["pool", "ray"])
def test_workers_die_when_their_parent_is_killed(script: str):
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    workers = [int(p) for p in parent.stdout.readline().split()]
    assert workers and all(alive(p) for p in workers)
    os.kill(parent.pid, signal.SIGKILL)
    parent.wait()
    deadline = time.monotonic() + 20
    while any(alive(p) for p in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(alive(p) for p in workers), "a worker outlived its parent"
