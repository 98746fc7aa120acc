"""A job's output folder: claimed by one process, never silently overwritten, resumable step by step.

:class:`JobFolder` is how ``run``, ``dagger`` and ``experiment`` own their ``--out``:

- **No silent overwrite.** An existing file, or a non-empty folder, is refused with one line unless
  ``--resume`` (continue the job recorded there) or ``--force`` (replace it) is given.
- **One job per folder.** A lock file holds the owner's host and PID; a second job is refused
  while the owner lives, and a lock whose owner died (a kill -9) is taken over.
- **Progress on disk.** ``job.json`` records each finished step with the files it produced
  (written atomically after every step). A resumed job skips every step recorded there whose
  files still exist and redoes the rest; the steps are deterministic, so the job ends as an
  uninterrupted one would. Files of a step that was cut short are never listed, so nothing reads them.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import socket
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from drive_il.errors import OutputError
from drive_il.jobs import files

MANIFEST = "job.json"
LOCK = ".drive-il.lock"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class Lock:
    """A lock file naming its owner's host and PID: one writer per output; a dead owner's lock is taken over."""

    def __init__(self, path: Path, *, what: str) -> None:
        self.path, self._what = path, what

    def acquire(self) -> None:
        host = socket.gethostname()
        for _ in range(2):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                self._take_over_stale(host)
                continue
            except OSError as exc:
                raise files.cannot_write(Path(self._what), exc) from None
            with os.fdopen(fd, "w") as f:
                json.dump({"pid": os.getpid(), "host": host}, f)
            return
        raise OutputError(f"{self.path}: cannot take the lock")

    def _take_over_stale(self, host: str) -> None:
        """Remove the lock if its owner is dead on this host; otherwise refuse with who holds it."""
        try:
            owner = json.loads(self.path.read_text())
            pid, owner_host = int(owner["pid"]), str(owner["host"])
        except (OSError, ValueError, KeyError, TypeError):
            pid, owner_host = -1, host  # unreadable: its writer died between creating and writing it
        if owner_host != host:
            raise OutputError(
                f"{self._what}: in use by a job on {owner_host} (delete {self.path} if it is gone)"
            )
        if pid > 0 and _alive(pid):
            raise OutputError(f"{self._what}: in use by another job (process {pid})")
        with contextlib.suppress(FileNotFoundError):
            self.path.unlink()

    def release(self) -> None:
        with contextlib.suppress(OSError, ValueError):
            if json.loads(self.path.read_text()).get("pid") == os.getpid():
                self.path.unlink()

    def __enter__(self) -> Lock:
        self.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def _refusal(path: Path, *, folder: bool, force: bool) -> str | None:
    """Why an existing ``path`` may not be written (None: it may)."""
    if not path.exists():
        return None
    if folder != path.is_dir():
        return f"exists and is not a {'folder' if folder else 'file'}"
    if folder and not any(path.iterdir()):
        return None
    return None if force else f"exists{' and is not empty' if folder else ''}; --force replaces it"


@contextlib.contextmanager
def _claimed(path: str | Path, *, folder: bool, force: bool) -> Iterator[Path]:
    path = Path(path)
    if (why := _refusal(path, folder=folder, force=force)) is not None:
        raise OutputError(f"{path}: {why}")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise files.cannot_write(path.parent, exc) from None
    with Lock(path.with_name(f".{path.name}.lock"), what=str(path)):
        yield path


def claimed_file(path: str | Path, *, force: bool):
    """Own the output file ``path`` for a block: refused if it exists (unless ``force``) or another job writes it."""
    return _claimed(path, folder=False, force=force)


def claimed_folder(path: str | Path, *, force: bool):
    """Own an output folder written whole (a student): refused if it holds anything (unless ``force``) or is in use."""
    return _claimed(path, folder=True, force=force)


class JobFolder:
    """The claimed output folder of one job of ``kind`` on one scenario (a context manager that releases the lock).

    ``scenario_hash`` identifies what the job computes: resuming a folder started on another
    scenario (or with other settings that enter the hash) is refused rather than mixed.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        kind: str,
        scenario_hash: str,
        command: str,
        resume: bool = False,
        force: bool = False,
    ) -> None:
        if resume and force:
            raise OutputError("--resume and --force: choose one (continue the job, or replace it)")
        self.path = Path(path)
        self.kind = kind
        self._owner = Lock(self.path / LOCK, what=str(self.path))
        self._created = not self.path.exists()
        self._check_target(resume=resume, force=force)
        self._acquire()
        try:
            self._steps = self._read_manifest(scenario_hash) if resume else {}
            if force:
                self._clear()
            self._manifest = {"kind": kind, "scenario_hash": scenario_hash, "command": command}
            self._write()
        except BaseException:
            self.release()
            raise

    # ------------------------------------------------------------------ steps

    def done(self, step: str) -> dict[str, Any] | None:
        """The data recorded with ``step`` if it finished (and its files are all still there), else None."""
        entry = self._steps.get(step)
        if entry is None or not all((self.path / f).exists() for f in entry["files"]):
            return None
        return entry["data"]

    def complete(self, step: str, *, outputs: list[Path] = (), data: dict[str, Any] | None = None) -> None:
        """Record ``step`` as finished, with the files or folders it produced (inside this folder)."""
        self._steps[step] = {"files": [self.relative(p) for p in outputs], "data": data or {}}
        self._write()

    def relative(self, path: Path) -> str:
        return Path(path).resolve().relative_to(self.path.resolve()).as_posix()

    @property
    def resumed_steps(self) -> int:
        return len(self._steps)

    # ------------------------------------------------------------------ claiming

    def _check_target(self, *, resume: bool, force: bool) -> None:
        if self.path.exists() and not self.path.is_dir():
            raise OutputError(f"{self.path}: exists and is a file; --out names a folder")
        if resume or force or not self.path.exists():
            return
        if any(self.path.iterdir()):
            raise OutputError(
                f"{self.path}: exists and is not empty; --resume continues the job recorded there, --force replaces it"
            )

    def _acquire(self) -> None:
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise files.cannot_write(self.path, exc) from None
        self._owner.acquire()

    def _read_manifest(self, scenario_hash: str) -> dict[str, dict]:
        manifest_path = self.path / MANIFEST
        if not manifest_path.exists():
            if any(p.name != LOCK for p in self.path.iterdir()):
                raise OutputError(
                    f"{manifest_path}: missing, so there is no job to resume here (--force replaces the folder)"
                )
            return {}
        try:
            doc = json.loads(manifest_path.read_text())
            steps = doc["steps"]
            kind, recorded = doc["kind"], doc["scenario_hash"]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise OutputError(f"{manifest_path}: unreadable ({exc}); --force replaces the folder") from None
        if not isinstance(steps, dict) or not all(
            isinstance(e, dict) and isinstance(e.get("files"), list) and isinstance(e.get("data"), dict)
            for e in steps.values()
        ):
            raise OutputError(
                f"{manifest_path}: steps: expected step -> {{files: [...], data: {{...}}}}; --force replaces it"
            )
        if kind != self.kind:
            raise OutputError(f"{manifest_path}: kind: this folder holds a `{kind}` job, not `{self.kind}`")
        if recorded != scenario_hash:
            raise OutputError(
                f"{manifest_path}: scenario_hash: the job was started on another scenario or settings; "
                "--force replaces it"
            )
        return steps

    def _clear(self) -> None:
        for child in self.path.iterdir():
            if child.name == LOCK:
                continue
            try:
                shutil.rmtree(child) if child.is_dir() and not child.is_symlink() else child.unlink()
            except OSError as exc:
                raise files.cannot_write(child, exc) from None

    def _write(self) -> None:
        files.write_json(self.path / MANIFEST, {**self._manifest, "steps": self._steps})

    def release(self) -> None:
        self._owner.release()

    def __enter__(self) -> JobFolder:
        return self

    def __exit__(self, exc_type, *exc: object) -> None:
        if exc_type is not None and self._created and not self._steps:
            # A job refused before its first step (a seed plan that does not fit) leaves no folder behind.
            self.release()
            shutil.rmtree(self.path, ignore_errors=True)
            return
        self.release()
