"""Logs out to other tools: imitation's ``Transitions`` layout as ``.npz`` (Minari: :mod:`.minari_export`).

The arrays are what :func:`~drive_il.recording.dataset.load_dataset` reads, laid out as the
``imitation`` library's ``Transitions`` (``obs``, ``acts``, ``next_obs``, ``dones``, plus ``infos``
columns): ``acts`` are the expert's labels, the executed actions and who drove go beside them, so a
learner trained from the file learns what DAgger learns.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from drive_il.errors import DriveILError
from drive_il.jobs import files
from drive_il.recording.dataset import Dataset, load_dataset


class ExportError(DriveILError):
    """An export the logs or this machine cannot make."""


def transitions(data: Dataset) -> dict[str, np.ndarray]:
    """imitation's Transitions arrays of ``data``: one row per labelled state, in episode and step order.

    Returns ``obs`` ``(N, *shape)``, ``acts`` ``(N,)`` meta-action values or ``(N, 2)`` (acceleration
    [m/s^2], steering [rad]), ``next_obs`` (the next step's observation; an episode's last row repeats its
    own), ``dones`` ``(N,)`` (the episode's last labelled state), and ``infos_*`` columns: the executed
    action, ``expert_drove``, ``episode``, ``step``, ``seed``, ``round``.
    """
    order = np.lexsort((data.step, data.episode))
    episode, step = data.episode[order], data.step[order]
    last = np.r_[episode[1:] != episode[:-1], True]
    obs = data.observations[order]
    following = np.where(last, np.arange(len(order)), np.arange(len(order)) + 1)
    meta = data.action_space == "discrete_meta"
    acts = data.label_meta[order].astype(np.int64) if meta else data.label_continuous[order]
    executed = data.executed_meta[order].astype(np.int64) if meta else data.executed_continuous[order]
    return {
        "obs": obs,
        "acts": acts,
        "next_obs": obs[following],
        "dones": last,
        "infos_executed": executed,
        "infos_expert_drove": data.expert_drove[order],
        "infos_episode": episode,
        "infos_step": step,
        "infos_seed": data.seed[order],
        "infos_round": data.round[order],
    }


def export_npz(logs: list[Path], out: Path) -> int:
    """Write ``out`` (atomically) from ``logs``; the number of transitions written."""
    arrays = transitions(load_dataset(logs))
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    files.write_bytes(out, buffer.getvalue())
    return len(arrays["dones"])
