"""Outputs that exist are refused with one line unless --force; two writers never share one output."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from drive_il.errors import OutputError
from drive_il.jobs.folder import Lock, claimed_file


def drive_il(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "drive_il.cli.main", *args], capture_output=True, text=True, timeout=300
    )


def test_collect_refuses_an_existing_log_and_force_replaces_it(tmp_path: Path):
    log = tmp_path / "demo.mcap"
    collect = ("collect", "highway", "--policy", "autopilot", "--episodes", "1", "--out", str(log))
    assert drive_il(*collect).returncode == 0
    before = log.read_bytes()
    second = drive_il(*collect)
    assert second.returncode == 2 and second.stderr.strip() == f"{log}: exists; --force replaces it"
    assert log.read_bytes() == before
    assert drive_il(*collect, "--force").returncode == 0


def test_a_second_writer_of_one_output_is_refused_while_the_first_lives(tmp_path: Path):
    log = tmp_path / "demo.mcap"
    refused = pytest.raises(OutputError, match=rf"{log}: in use by another job \(process {os.getpid()}\)")
    with claimed_file(log, force=False), refused, claimed_file(log, force=False):
        pass
    assert not (tmp_path / ".demo.mcap.lock").exists()


def test_an_unreadable_lock_counts_as_a_dead_owner(tmp_path: Path):
    lock = tmp_path / ".x.lock"
    lock.write_text("{")
    with Lock(lock, what="x"):
        assert json.loads(lock.read_text())["pid"] == os.getpid()
    assert not lock.exists()
