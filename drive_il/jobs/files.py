"""Atomic outputs: every file drive-il writes appears whole or not at all.

A file is written to a hidden sibling (``.NAME.partial``), flushed, fsynced and renamed over
its final name, and the folder is fsynced so the rename itself survives a power cut. A kill,
a full disk or a crash mid-write leaves at most the hidden partial file, which no command reads
(a 0-byte ``curves.json`` after a disk-full ``train bc`` is what this replaces). A folder (a
student) is written the same way: built under a hidden name, then renamed into place.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
from collections.abc import Iterator
from pathlib import Path

from drive_il.errors import OutputError

PARTIAL_SUFFIX = ".partial"


def json_safe(value):
    """``value`` with NaN and infinities replaced by null, in nested dicts, lists and tuples too: they are
    not JSON, and every reader here takes null for NaN."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    return value


def partial_path(path: Path) -> Path:
    """The hidden sibling ``path`` is written to before it is renamed into place."""
    return path.with_name(f".{path.name}{PARTIAL_SUFFIX}")


def cannot_write(path: Path, exc: OSError) -> OutputError:
    """The one-line error of an OS refusal (disk full, permission denied) naming the output."""
    return OutputError(f"{path}: cannot write: {exc.strerror or exc}")


def fsync_folder(folder: Path) -> None:
    """Make a rename inside ``folder`` durable (a no-op where folders cannot be opened, e.g. Windows)."""
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; an OS refusal is an :class:`OutputError`."""
    path = Path(path)
    if path.exists() and not path.is_file():
        raise OutputError(f"{path}: exists and is not a regular file; name a file to write")
    partial = partial_path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(partial, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(partial, path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            partial.unlink()
        raise cannot_write(path, exc) from None
    fsync_folder(path.parent)
    return path


def write_text(path: str | Path, text: str) -> Path:
    return write_bytes(path, text.encode("utf-8"))


def write_json(
    path: str | Path, document, *, indent: int = 1, allow_nan: bool = True, sort_keys: bool = False
) -> Path:
    """``document`` as JSON with a final newline, atomically (``allow_nan=False``: strict JSON, NaN is an error)."""
    return write_text(
        path, json.dumps(document, indent=indent, allow_nan=allow_nan, sort_keys=sort_keys) + "\n"
    )


@contextlib.contextmanager
def folder(path: str | Path) -> Iterator[Path]:
    """Build a folder under a hidden name and rename it to ``path`` when the block ends without error.

    An existing ``path`` is replaced only then, so a reader sees the old folder or the new one,
    never a mixture; on error the partial folder is removed and ``path`` is left as it was.
    """
    path = Path(path)
    partial = partial_path(path)
    try:
        shutil.rmtree(partial, ignore_errors=True)
        partial.mkdir(parents=True)
    except OSError as exc:
        raise cannot_write(path, exc) from None
    try:
        yield partial
        for file in partial.iterdir():
            with open(file, "rb") as f:
                os.fsync(f.fileno())
        old = path.with_name(f".{path.name}.old")
        if path.exists():
            shutil.rmtree(old, ignore_errors=True)
            os.replace(path, old)
        os.replace(partial, path)
        shutil.rmtree(old, ignore_errors=True)
        fsync_folder(path.parent)
    except OSError as exc:
        shutil.rmtree(partial, ignore_errors=True)
        raise cannot_write(path, exc) from None
    except OutputError as exc:  # a file inside failed: name it where the user will look for it
        shutil.rmtree(partial, ignore_errors=True)
        raise OutputError(str(exc).replace(str(partial), str(path), 1)) from None
    except BaseException:
        shutil.rmtree(partial, ignore_errors=True)
        raise
