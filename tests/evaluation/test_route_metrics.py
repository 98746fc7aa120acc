"""Route metrics on synthetic episodes: progress stops where the ego went off its route, exits taken are counted."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from test_metrics import record

from drive_il.evaluation.metrics import path_length_m, route_progress_m, summarize
from drive_il.sim.backend import Event, EventKind


def test_progress_stops_at_the_off_route_event():
    position = np.array([[0.0, 0.0], [10.0, 0.0], [20.0, 0.0], [35.0, 0.0]])
    time = np.array([0.0, 1.0, 2.0, 3.0])
    assert route_progress_m(position, time) == path_length_m(position) == 35.0
    assert route_progress_m(position, time, 2.0) == 10.0, "the positions from the event on do not count"
    assert route_progress_m(position, time, 0.0) == 0.0


def _towards(rec, *events):
    return dataclasses.replace(rec, destination="exit", events=tuple(events))


def test_the_summary_counts_exits_taken_and_cuts_progress_off_route():
    taken = _towards(record([10.0] * 5), Event(EventKind.DESTINATION, 2.0, "1->2:6"))
    missed = _towards(record([10.0] * 5), Event(EventKind.OFF_ROUTE, 3.0, "2->3:0"))
    s = summarize([taken, missed])
    assert s.destination_rate == 0.5
    assert s.destination_rate_ci95[0] < 0.5 < s.destination_rate_ci95[1]
    assert s.progress_m == pytest.approx((40.0 + 20.0) / 2)


def test_scenarios_without_a_destination_have_no_destination_rate_and_the_old_progress():
    plain = [record([10.0] * 5), record([5.0] * 3)]
    s = summarize(plain)
    assert math.isnan(s.destination_rate) and s.to_json()["destination_rate"] is None
    assert s.to_json()["destination_rate_ci95"] == [None, None], "JSON has no NaN"
    assert s.progress_m == (40.0 + 10.0) / 2
