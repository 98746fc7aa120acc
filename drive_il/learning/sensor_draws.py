"""Training data seen through more than one draw of the student's sensor (``student.sensor_draws``).

The expert labels the privileged world; the student sees one noisy, lossy draw of it. Every log keeps the
world of every step, so the same labelled states can be observed again with fresh sensor noise and dropouts,
as often as wanted and without asking the expert anything: more samples of p(observation | state) for the
same labels. Counts of labels stay those of the recorded data: the draws are training rows, not labels.
"""

from __future__ import annotations

from collections.abc import Callable

from drive_il.config import Scenario
from drive_il.recording.dataset import Dataset, SensorDraw, stacked_draws
from drive_il.sensors.factory import make_sensor


def with_sensor_draws(recorded: Dataset, load: Callable[..., Dataset], scenario: Scenario) -> Dataset:
    """``recorded``, stacked with ``scenario.student.sensor_draws - 1`` fresh draws of the same rows.

    ``load(sensor_draw=draw)`` loads exactly the rows of ``recorded`` (the same logs and filters) through ``draw``;
    with ``sensor_draws: 1`` it is not called and ``recorded`` comes back as it is.
    """
    draws = scenario.student.sensor_draws
    if draws == 1:
        return recorded
    return stacked_draws(
        recorded,
        [load(sensor_draw=SensorDraw(sensor=make_sensor(scenario.sensor), draw=d)) for d in range(1, draws)],
    )
