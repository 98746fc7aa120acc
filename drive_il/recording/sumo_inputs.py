"""A SUMO log carries its scenario's input files and replays from them, never from the paths it names.

The scenario copy in a log's metadata names its network and route files by the absolute
paths they had where it was recorded. Trusting those paths would let a log handed to you
make drive-il read any file and, through ``sumo.cache_dir``, choose where netconvert
writes; and a log whose files had moved would not replay at all. So the writer embeds each
file's content (small XML files), and :func:`relocate` rewrites the copy to read them from
a folder drive-il chooses, ``<DEFAULT_CACHE_DIR>/inputs/<sha256 of the contents>/``, under
names drive-il chooses, and to build its networks in drive-il's own cache.

A log written before the files were embedded replays from the files it names only when they
are regular files whose contents still give the world hash the log recorded
(:func:`check_named_files`); its ``cache_dir`` is replaced all the same.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from drive_il.config import Scenario
from drive_il.config_sumo import DEFAULT_CACHE_DIR, SumoConfig

METADATA_KEY = "sumo_inputs"
"""The metadata entry that holds ``{field: file content}`` (see :meth:`SumoConfig.files`)."""


def embedded(config: SumoConfig) -> str:
    """The metadata value: every input file's text by its field name, as JSON."""
    return json.dumps(
        {field: Path(path).read_text(encoding="utf-8") for field, path in config.files().items()},
        sort_keys=True,
    )


def file_name(field: str, network: str) -> str:
    """The name a relocated input gets: chosen here from its field, never taken from the log."""
    if field == "network":
        return "network.nod.xml" if network.endswith(".nod.xml") else "network.net.xml"
    if field.startswith("routes."):
        return f"routes-{int(field.removeprefix('routes.'))}.rou.xml"
    return {"edges": "edges.edg.xml", "connections": "connections.con.xml"}[field]


def expected_fields(sumo: dict) -> set[str]:
    """The input fields a ``sumo:`` section (as JSON) names."""
    fields = {"network", *(f"routes.{i}" for i in range(len(sumo.get("routes") or ())))}
    return fields | {f for f in ("edges", "connections") if sumo.get(f) is not None}


def relocate(document: dict, inputs: dict[str, str], *, cache: Path = Path(DEFAULT_CACHE_DIR)) -> dict:
    """``document`` (a scenario as JSON) reading its SUMO files from ``inputs``, written under ``cache``.

    Raises ValueError when ``inputs`` does not hold exactly the files the section names.
    """
    sumo = dict(document["sumo"])
    if not isinstance(inputs, dict) or set(inputs) != expected_fields(sumo):
        raise ValueError("its embedded SUMO files do not match its scenario's sumo section")
    network = str(sumo.get("network", ""))
    digest = hashlib.sha256(json.dumps(inputs, sort_keys=True).encode()).hexdigest()[:20]
    folder = cache / "inputs" / digest
    folder.mkdir(parents=True, exist_ok=True)
    paths = {field: folder / file_name(field, network) for field in inputs}
    for field, path in paths.items():
        if not path.is_file() or path.read_text(encoding="utf-8") != inputs[field]:
            partial = path.with_name(f".{path.name}.{os.getpid()}.partial")
            partial.write_text(str(inputs[field]), encoding="utf-8")
            os.replace(partial, path)  # parallel replays never read a half-written file
    for field in ("network", "edges", "connections"):
        if field in paths:
            sumo[field] = str(paths[field])
    sumo["routes"] = [str(paths[f"routes.{i}"]) for i in range(len(sumo["routes"]))]
    sumo["cache_dir"] = str(cache)
    return {**document, "sumo": sumo}


def own_cache(document: dict, *, cache: Path = Path(DEFAULT_CACHE_DIR)) -> dict:
    """``document`` with the cache folder drive-il chooses instead of the one it names."""
    return {**document, "sumo": {**document["sumo"], "cache_dir": str(cache)}}


def check_named_files(scenario: Scenario, world_hash: str) -> str | None:
    """Why an older log's named SUMO files cannot be used (None when they can).

    Only regular files are read (never a device or a pipe), and only to compare their contents
    with the world hash the log recorded.
    """
    for field, path in scenario.sumo.files().items():
        if not Path(path).is_file():
            return f"sumo.{field}: {path} is gone (moved?)"
    if scenario.world_hash() != world_hash:
        return "its SUMO files changed since it was recorded"
    return None
