"""Worlds and roads survive the trip through their log messages, routes and priorities included."""

from __future__ import annotations

import dataclasses

from drive_il.recording import codec
from drive_il.recording.schema import message_class
from drive_il.scenarios import load_scenario
from drive_il.sim.factory import make_backend


def test_a_roundabout_world_round_trips_with_routes_and_priorities():
    with make_backend(load_scenario("roundabout")) as backend:
        world = backend.reset(seed=3)
    lanes = tuple(dataclasses.replace(lane, priority=lane.id % 3) for lane in world.lanes)
    world = dataclasses.replace(world, lanes=lanes)
    road = message_class("Road").FromString(codec.road_message(lanes, episode=0).SerializeToString())
    decoded_lanes = codec.lanes_from_message(road)
    assert [lane.priority for lane in decoded_lanes] == [lane.priority for lane in lanes]
    message = message_class("World").FromString(codec.world_message(world, episode=0).SerializeToString())
    decoded = codec.world_from_message(message, decoded_lanes)
    assert decoded.routes == world.routes and any(len(r) > 1 for r in decoded.routes)
    assert decoded.same_as(world) == (True, "")


def test_a_world_without_routes_decodes_without_routes():
    with make_backend(load_scenario("highway")) as backend:
        world = dataclasses.replace(backend.reset(seed=0), routes=())
    message = message_class("World").FromString(codec.world_message(world, episode=0).SerializeToString())
    assert codec.world_from_message(message, world.lanes).routes == ()
