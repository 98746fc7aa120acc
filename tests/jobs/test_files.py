"""Atomic outputs: a file or folder appears whole or not at all; OS refusals are one-line errors."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from drive_il.errors import OutputError
from drive_il.jobs import files


def test_a_write_replaces_the_old_file_whole_and_leaves_no_partial(tmp_path: Path):
    path = tmp_path / "a.json"
    path.write_text("old\n")
    files.write_json(path, {"x": 1})
    assert path.read_text() == '{\n "x": 1\n}\n'
    assert [p.name for p in tmp_path.iterdir()] == ["a.json"]


def test_a_failed_write_keeps_the_old_file(tmp_path: Path):
    path = tmp_path / "a.json"
    path.write_text("old\n")
    with pytest.raises(ValueError):
        files.write_json(path, {"x": float("nan")}, allow_nan=False)
    assert path.read_text() == "old\n"


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_permission_denied_is_one_line_naming_the_file(tmp_path: Path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        with pytest.raises(OutputError, match=r"locked/a.json: cannot write: Permission denied$"):
            files.write_text(locked / "a.json", "x")
    finally:
        locked.chmod(0o700)


def test_a_write_the_disk_refuses_is_one_line_and_leaves_the_old_file(tmp_path: Path):
    """A file-size limit makes the OS refuse mid-write, as a full disk would (in a child process)."""
    path = tmp_path / "curves.json"
    path.write_text("old\n")
    code = (
        "import resource, signal, sys\n"
        "from drive_il.errors import OutputError\n"
        "from drive_il.jobs import files\n"
        "signal.signal(signal.SIGXFSZ, signal.SIG_IGN)\n"
        "resource.setrlimit(resource.RLIMIT_FSIZE, (1000, 1000))\n"
        "try:\n"
        f"    files.write_bytes({str(path)!r}, bytes(5000))\n"
        "except OutputError as exc:\n"
        "    print(exc)\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert result.stdout.strip() == f"{path}: cannot write: File too large", result.stderr
    assert path.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["curves.json"]


def test_a_folder_appears_only_when_complete(tmp_path: Path):
    target = tmp_path / "student"
    target.mkdir()
    (target / "old.txt").write_text("old")
    with pytest.raises(RuntimeError), files.folder(target) as partial:
        (partial / "new.txt").write_text("new")
        raise RuntimeError("crash while writing")
    assert [p.name for p in target.iterdir()] == ["old.txt"], "a failed write leaves the old folder"
    assert [p.name for p in tmp_path.iterdir()] == ["student"], "and no partial folder"
    with files.folder(target) as partial:
        (partial / "new.txt").write_text("new")
    assert [p.name for p in target.iterdir()] == ["new.txt"]
    assert [p.name for p in tmp_path.iterdir()] == ["student"]


def test_a_device_or_folder_is_never_replaced(tmp_path: Path):
    with pytest.raises(OutputError, match="exists and is not a regular file"):
        files.write_text(tmp_path, "x")
    with pytest.raises(OutputError, match="exists and is not a regular file"):
        files.write_text("/dev/null", "x")
    assert Path("/dev/null").is_char_device()
