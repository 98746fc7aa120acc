"""The shipped Foxglove layout names only topics and fields a real log has."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from drive_il.policies.registry import policy_factory
from drive_il.recording.reader import info, iter_messages
from drive_il.recording.scene import EGO_FRAME
from drive_il.rollout.collection import record_episodes
from drive_il.scenarios import load_scenario

LAYOUT = Path(__file__).resolve().parents[2] / "foxglove" / "drive_il.json"


def _paths(layout: dict) -> list[str]:
    """Every message path the layout's panels read (``/topic.field[0]``)."""
    out = []
    for config in layout["configById"].values():
        out += [p["value"] for p in config.get("paths", [])]
        if "topicPath" in config:
            out.append(config["topicPath"])
    return out


@pytest.fixture(scope="module")
def expert_log(tmp_path_factory) -> Path:
    """One 3-second expert episode with its labels, plans and scene: every topic a layout may read."""
    s = load_scenario("highway")
    scenario = s.model_copy(update={"road": s.road.model_copy(update={"duration_s": 3})})
    (chunk,) = record_episodes(scenario, policy_factory("expert"), [5], tmp_path_factory.mktemp("fox") / "e.mcap",
                               scene=True, whole=True)  # fmt: skip
    return chunk.path


def test_every_topic_and_field_of_the_layout_is_in_a_real_log(expert_log):
    layout = json.loads(LAYOUT.read_text())
    topics = info(expert_log)["topics"]
    scene_topics = set(layout["configById"]["3D!drive_il_scene"]["topics"])
    assert scene_topics <= set(topics)
    assert layout["configById"]["3D!drive_il_scene"]["followTf"] == EGO_FRAME
    paths = _paths(layout)
    assert {"/drive_il/control.driver", "/drive_il/control.reason", "/drive_il/world.speed_mps[0]"} <= set(
        paths
    )
    for path in paths:
        topic, _, field = path.partition(".")
        assert topic in topics, path
        if not field:
            continue
        message = next(m for _, _, m in iter_messages(expert_log, [topic]))
        name = re.sub(r"\[\d+\]$", "", field)
        assert name in message.DESCRIPTOR.fields_by_name, path


def test_the_layout_tree_places_every_panel_once():
    layout = json.loads(LAYOUT.read_text())

    def leaves(node) -> list[str]:
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(layout["layout"])) == sorted(layout["configById"])
