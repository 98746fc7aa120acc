"""Offscreen rendering without a desktop session.

pygame's SDL prints "XDG_RUNTIME_DIR is invalid or not set in the environment." on every display
initialisation where the variable is missing (CI, nohup, containers), twice per ``make demo``. An
offscreen surface needs no session; a private directory silences it and changes no pixel.
"""

from __future__ import annotations

import os
import stat
import tempfile


def ensure_runtime_dir() -> None:
    """Point ``XDG_RUNTIME_DIR`` at a private (0700) temporary directory unless it names a usable one."""
    current = os.environ.get("XDG_RUNTIME_DIR")
    if current and os.path.isdir(current) and stat.S_IMODE(os.stat(current).st_mode) == 0o700:
        return
    os.environ["XDG_RUNTIME_DIR"] = tempfile.mkdtemp(prefix="drive_il_runtime_")
