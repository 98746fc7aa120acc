"""Where a result came from: the command line that made it and the source it ran.

A report that says ``drive-il run`` cannot be rerun; one that says ``drive-il run highway --out
logs/demo --resume`` at commit ``7d2d259`` (with uncommitted changes, if any) can.
"""

from __future__ import annotations

import shlex
import subprocess
import sys
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def command_line(argv: list[str] | None = None) -> str:
    """``drive-il`` and the arguments this process was started with, quoted for a shell."""
    args = sys.argv[1:] if argv is None else argv
    return shlex.join(["drive-il", *args])


def source_commit() -> str:
    """The git commit drive-il runs from (``+dirty`` with uncommitted changes), or ``unknown`` outside a checkout."""
    try:
        run = lambda *a: subprocess.run(  # noqa: E731
            ["git", *a], cwd=_PACKAGE, capture_output=True, text=True, timeout=5, check=True
        ).stdout.strip()
        commit = run("rev-parse", "--short=12", "HEAD")
        dirty = bool(run("status", "--porcelain", "--untracked-files=no"))
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return commit + ("+dirty" if dirty else "")
