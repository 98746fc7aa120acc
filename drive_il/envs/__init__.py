"""drive-il scenarios as gymnasium environments: ``import drive_il.envs``, then ``gymnasium.make("drive_il/highway")``.

Every shipped scenario is registered as ``drive_il/<name>``; ``gymnasium.make("drive_il/scenario",
scenario="path/to/file.yaml")`` opens any scenario file. See :class:`~drive_il.envs.env.DriveILEnv`.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from drive_il.envs.env import DriveILEnv
from drive_il.scenarios import shipped_scenarios

ENTRY_POINT = "drive_il.envs.env:DriveILEnv"


def _register() -> None:
    for name in shipped_scenarios():
        if f"drive_il/{name}" not in registry:
            register(id=f"drive_il/{name}", entry_point=ENTRY_POINT, kwargs={"scenario": name})
    if "drive_il/scenario" not in registry:
        register(id="drive_il/scenario", entry_point=ENTRY_POINT)


_register()

__all__ = ["DriveILEnv"]
