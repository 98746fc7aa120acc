"""The ``sumo:`` section of a scenario: network, demand, timing and the ego, for the libsumo backend.

Kept apart from :mod:`drive_il.config` so the SUMO-specific fields live next to
each other. File paths are resolved against the scenario file's folder while the
scenario is parsed (``load_scenario`` passes it as validation context), and
stored absolute. A relative path stays inside that folder: ``../`` that climbs out
of it is refused, so a scenario someone hands you reads only the files beside it,
unless it spells out an absolute path (your own file's choice, in plain sight).
A log carries its SUMO files' contents, and replaying it never uses the paths or
the cache folder its embedded copy names (:mod:`drive_il.recording.sumo_inputs`).
Whether the files exist and parse is the backend's check (``check_sumo``), so
that every problem comes back as one ``FILE: field: what is wrong`` line.
"""

from __future__ import annotations

import enum
import hashlib
import os
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator, model_validator

from drive_il.config_seeds import MAX_SEED

NETWORK_SUFFIXES = (".net.xml", ".nod.xml")
DEFAULT_CACHE_DIR = "logs/sumo-cache"
"""Where built networks (and a replayed log's SUMO files) are kept, relative to the working folder."""


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, use_enum_values=False)


def _resolve(value: str, info: ValidationInfo) -> str:
    """``value`` made absolute against the scenario file's folder (the cwd without one), never above it."""
    path = Path(value).expanduser()
    if not path.is_absolute():
        base = Path((info.context or {}).get("base_dir") or Path.cwd()).absolute()
        inside = Path(os.path.normpath(base / path))
        if not inside.is_relative_to(os.path.normpath(base)):
            raise ValueError(
                f"{value!r} leaves the scenario's folder {base}; keep the file beside the scenario "
                "or give its absolute path"
            )
        path = inside
    return str(path.resolve())


class CollisionAction(enum.StrEnum):
    """SUMO's ``--collision.action``: what SUMO does with vehicles that collide."""

    WARN = "warn"
    """Keep both (the backend ends the episode when the ego is involved)."""
    REMOVE = "remove"
    TELEPORT = "teleport"
    NONE = "none"


class SumoEgoConfig(_Frozen):
    """Where and how the ego enters: SUMO inserts it like any vehicle of its route."""

    route: tuple[str, ...] = Field(min_length=1, description="edge ids the ego drives, in order")
    vtype: str = Field(default="ego", min_length=1, description="vType id defined in the route files")
    depart_time_s: float = Field(
        default=60.0, ge=0, le=36000, description="warm-up before the ego enters, so traffic is present [s]"
    )
    depart_lane: str = Field(default="best", description="SUMO departLane: an index, best, free, random")
    depart_pos: str = Field(default="base", description="SUMO departPos: metres, base, free, random_free")
    depart_speed: str = Field(default="desired", description="SUMO departSpeed: m/s, desired, max, avg")


class SumoConfig(_Frozen):
    """Network, demand and timing of a SUMO scenario.

    ``network`` is a ``.net.xml``, or a plain ``.nod.xml`` together with ``edges`` (and optionally
    ``connections``): the backend builds those with SUMO's netconvert once and caches the result
    by content under ``cache_dir``.
    """

    network: str = Field(description=".net.xml, or the .nod.xml of a plain network")
    edges: str | None = Field(default=None, description=".edg.xml (plain network only)")
    connections: str | None = Field(default=None, description=".con.xml (plain network only, optional)")
    routes: tuple[str, ...] = Field(min_length=1, description="route/flow .rou.xml files: types and demand")
    internal_lanes: bool = Field(
        default=False,
        description="build a plain network with junction-internal lanes, so vehicles cross junctions on "
        "lanes (and can meet there) instead of jumping from one edge to the next",
    )
    cache_dir: str = Field(default=DEFAULT_CACHE_DIR, description="where built networks are kept")
    step_length_s: float = Field(default=0.1, gt=0, le=1, description="SUMO's simulation step [s]")
    seed: int = Field(
        default=0, ge=0, le=MAX_SEED, description="mixed with the episode seed into SUMO's --seed"
    )
    demand_scale: float = Field(default=1.0, gt=0, le=20, description="SUMO --scale: multiplies the demand")
    duration_s: float = Field(gt=0, le=3600, description="episode length after the ego enters [s]")
    decision_hz: int = Field(gt=0, le=100, description="policy decisions per second [Hz]")
    collision_action: CollisionAction = CollisionAction.WARN
    time_to_teleport_s: float = Field(
        default=-1.0,
        ge=-1,
        le=36000,
        description="SUMO --time-to-teleport: jammed vehicles jump ahead (-1: never)",
    )
    emergency_decel_margin_mps2: float = Field(
        default=0.5, ge=0, le=20, description="braking harder than decel + this counts as emergency braking"
    )
    ego: SumoEgoConfig

    @field_validator("network", "edges", "connections")
    @classmethod
    def _absolute(cls, value: str | None, info: ValidationInfo) -> str | None:
        return None if value is None else _resolve(value, info)

    @field_validator("routes")
    @classmethod
    def _absolute_all(cls, value: tuple[str, ...], info: ValidationInfo) -> tuple[str, ...]:
        return tuple(_resolve(v, info) for v in value)

    @model_validator(mode="after")
    def _check(self) -> SumoConfig:
        if not self.network.endswith(NETWORK_SUFFIXES):
            raise ValueError(f"network must be a .net.xml or a .nod.xml file, got {Path(self.network).name}")
        plain = self.network.endswith(".nod.xml")
        if plain and self.edges is None:
            raise ValueError("a plain network (.nod.xml) needs edges: FILE.edg.xml")
        if not plain and (self.edges is not None or self.connections is not None or self.internal_lanes):
            raise ValueError("edges, connections and internal_lanes apply only to a plain network (.nod.xml)")
        steps = self.step_length_s * self.decision_hz
        if abs(1.0 / steps - round(1.0 / steps)) > 1e-9:
            raise ValueError(
                f"step_length_s ({self.step_length_s}) must divide the decision interval (1/{self.decision_hz} s)"
            )
        return self

    @property
    def steps_per_decision(self) -> int:
        return round(1.0 / (self.step_length_s * self.decision_hz))

    @property
    def decisions_per_episode(self) -> int:
        return round(self.duration_s * self.decision_hz)

    def files(self) -> dict[str, str]:
        """Every input file by its field name (``routes.0`` for the first route file)."""
        out = {"network": self.network}
        if self.edges is not None:
            out["edges"] = self.edges
        if self.connections is not None:
            out["connections"] = self.connections
        out.update({f"routes.{i}": path for i, path in enumerate(self.routes)})
        return out

    def fingerprint(self) -> dict:
        """The section with every file path replaced by the sha256 of its content (for the world hash).

        Same files anywhere on disk give the same fingerprint; an edited route file gives another.
        """
        # internal_lanes off is left out, so that scenarios from before the option keep their hash
        document = self.model_dump(
            mode="json", exclude={"cache_dir", *(() if self.internal_lanes else ("internal_lanes",))}
        )
        for field, path in self.files().items():
            digest = _file_digest(path)
            if "." in field:
                name, index = field.split(".")
                document[name][int(index)] = digest
            else:
                document[field] = digest
        return document


def _file_digest(path: str) -> str:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return "missing"
