"""The planner's plans for stored worlds are the stored plans (see :mod:`.reference`), and the roll-out's merged rows."""

from __future__ import annotations

import numpy as np
import pytest

from drive_il.experts.candidates import MetaActionController, meta_action_sequences
from drive_il.experts.frame import lane_frame
from drive_il.sim.actions import MetaAction

from .conftest import Car, road_world
from .reference import load_cases, planner_for
from .test_expert import discrete_expert

TOLERANCE = 1e-9
"""Far below any change to the model, above another CPU's last-bit differences in pow and exp."""


@pytest.fixture(scope="module")
def cases():
    return load_cases()


def test_every_stored_call_gives_the_stored_plan(cases):
    planners = {}
    assert {name for name, *_ in cases} == {"highway", "merge", "roundabout", "highway-continuous"}
    for i, (name, world, kwargs, expected) in enumerate(cases):
        planner = planners.setdefault(name, planner_for(name))
        got = planner.plan(world, **kwargs).arrays()
        assert got.keys() == expected.keys()
        for key, value in expected.items():
            where = f"case {i} ({name}, t={world.time_s}): {key}"
            if value.dtype.kind == "f":
                np.testing.assert_allclose(got[key], value, rtol=TOLERANCE, atol=TOLERANCE, err_msg=where)
            else:
                np.testing.assert_array_equal(got[key], value, err_msg=where)


def test_sequences_that_drive_alike_share_a_row():
    expert = discrete_expert()
    world = road_world(Car(0, 0, 30.0), [Car(60, 1, 25.0)])  # leftmost lane, top speed
    controller = MetaActionController(
        lane_frame(world, horizon_m=300.0),
        3,
        target_speeds=expert.target_speeds,
        current_target_speed=30.0,
        current_target_lane=0,
        boundary_every=4,
        accel_limit_mps2=10.0,
        tail_floor_mps=20.0,
        config=expert.config,
    )
    for k in (0, 4, 8):
        controller.fork(k, np.full(controller.v_target.shape, 30.0))
    rows, sequences = controller.rows, meta_action_sequences(3)
    first = sequences[:, 0]
    # LANE_LEFT in the leftmost lane and FASTER at the top speed are IDLE.
    for same in (MetaAction.LANE_LEFT, MetaAction.FASTER):
        np.testing.assert_array_equal(rows[first == same], rows[first == MetaAction.IDLE])
    assert len(np.unique(rows)) == rows.max() + 1 < len(sequences)
