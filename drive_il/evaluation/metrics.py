"""Driving metrics as small pure functions: per-episode arrays in, numbers out.

Per-episode functions take plain arrays so they can be tested on synthetic
data; :func:`summarize` aggregates a list of :class:`EpisodeRecord` into the
:class:`Summary` that tables and JSON reports print.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np

from drive_il.evaluation.records import EpisodeRecord, Outcome, completed
from drive_il.sim.backend import EventKind


def path_length_m(position_m: np.ndarray) -> float:
    """Distance driven along the path ``(T+1, 2)`` positions describe [m]."""
    if len(position_m) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(position_m, axis=0), axis=1).sum())


def route_progress_m(position_m: np.ndarray, time_s: np.ndarray, off_route_s: float = math.inf) -> float:
    """Distance driven [m] along ``(T+1, 2)`` positions at ``(T+1,)`` times until the ego went off its route.

    ``off_route_s`` is the time of the episode's OFF_ROUTE event (``inf``: none): driving on after
    missing an exit is not progress towards the destination, so the positions from then on do not
    count. Without the event this is :func:`path_length_m`, to the bit.
    """
    if not math.isfinite(off_route_s):
        return path_length_m(position_m)
    return path_length_m(position_m[: int(np.searchsorted(time_s, off_route_s, side="left"))])


def first_event_s(record: EpisodeRecord, kind: EventKind) -> float:
    """Time [s] of the first event of ``kind`` in the episode, ``inf`` when there is none."""
    return next((e.time_s for e in record.events if e.kind is kind), math.inf)


def episode_progress_m(record: EpisodeRecord) -> float:
    """An episode's progress [m]: :func:`route_progress_m` up to its OFF_ROUTE event, if any."""
    return route_progress_m(record.position_m, record.time_s, first_event_s(record, EventKind.OFF_ROUTE))


def episode_rows(records: Sequence[EpisodeRecord]) -> list[dict]:
    """One JSON row per episode (the ``episodes`` of an evaluation file): what pairing by seed reads.

    ``return`` is the backend's reward summed; measures of an error episode are NaN, with its ``error``.
    """
    return [
        {
            "seed": r.seed,
            "collided": r.collided,
            "offroad": bool(r.offroad.any()),
            "mean_speed_mps": float(r.speed_mps.mean()),
            "progress_m": episode_progress_m(r),
            "return": float(r.reward.sum()),
            "min_ttc_s": float(r.ttc_s.min()),
            "steps": r.steps,
            "error": r.error,
        }
        for r in records
    ]


def destination_reached(records: Sequence[EpisodeRecord]) -> tuple[int, int]:
    """``(reached, trials)``: episodes with a DESTINATION event among those driven towards a destination."""
    towards = [r for r in records if r.destination]
    return sum(math.isfinite(first_event_s(r, EventKind.DESTINATION)) for r in towards), len(towards)


def mean_abs_jerk_mps3(speed_mps: np.ndarray, dt_s: float) -> float:
    """Mean absolute longitudinal jerk from speeds sampled every ``dt_s`` [m/s^3].

    Sampled at the decision rate, so it measures jerk between decisions; NaN for
    fewer than three samples.
    """
    if len(speed_mps) < 3:
        return math.nan
    return float(np.abs(np.diff(speed_mps, n=2)).mean() / dt_s**2)


def lane_changes(lane_segment: np.ndarray, lane_index: np.ndarray) -> int:
    """Changes of lateral lane index within one road segment.

    Moving from one segment to the next (a ramp joining, a roundabout arc ending)
    is not a lane change, so transitions across segments are not counted.
    """
    same_segment = (lane_segment[1:] == lane_segment[:-1]) & (lane_segment[1:] >= 0)
    return int(np.count_nonzero(same_segment & (lane_index[1:] != lane_index[:-1])))


def lane_changes_per_min(lane_segment: np.ndarray, lane_index: np.ndarray, duration_s: float) -> float:
    if duration_s <= 0:
        return 0.0
    return lane_changes(lane_segment, lane_index) / (duration_s / 60.0)


def wilson_interval(successes: int, trials: int, z: float = 1.96) -> tuple[float, float]:
    """95% Wilson score interval of a binomial proportion; sensible at 0/n unlike the normal one."""
    if trials == 0:
        return (math.nan, math.nan)
    p = successes / trials
    denom = 1 + z**2 / trials
    centre = (p + z**2 / (2 * trials)) / denom
    half = z * math.sqrt(p * (1 - p) / trials + z**2 / (4 * trials**2)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


@dataclass(frozen=True)
class PairedOutcomes:
    """Two policies' collisions on the seeds both drove: the discordant pairs a paired test uses.

    Attributes:
        n: shared seeds.
        only_a: seeds where only policy A collided (McNemar's b).
        only_b: seeds where only policy B collided (McNemar's c).
        p_value: two-sided exact McNemar p, ``min(1, 2 P(X <= min(b, c)))`` for X ~ Bin(b + c, 1/2);
            1 when there are no discordant pairs.
    """

    n: int
    only_a: int
    only_b: int
    p_value: float


def mcnemar_exact_p(b: int, c: int) -> float:
    """Two-sided exact McNemar p-value from the discordant counts ``b`` and ``c``.

    5 vs 0 discordant pairs give p = 2 / 2**5 = 0.0625: five seeds cannot show a difference at 5%.
    """
    if b < 0 or c < 0:
        raise ValueError(f"discordant counts must be non-negative, got {b} and {c}")
    n = b + c
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, k) for k in range(min(b, c) + 1)) / 2.0**n
    return min(1.0, 2.0 * tail)


def paired_collisions(a: Mapping[int, bool], b: Mapping[int, bool]) -> PairedOutcomes:
    """Pair two policies' per-seed collision flags on their shared seeds."""
    shared = sorted(set(a) & set(b))
    only_a = sum(1 for s in shared if a[s] and not b[s])
    only_b = sum(1 for s in shared if b[s] and not a[s])
    return PairedOutcomes(
        n=len(shared), only_a=only_a, only_b=only_b, p_value=mcnemar_exact_p(only_a, only_b)
    )


def mean_ci95(values: Sequence[float]) -> tuple[float, float]:
    """Mean and the half-width of its 95% normal confidence interval."""
    x = np.asarray(values, np.float64)
    if x.size == 0:
        return (math.nan, math.nan)
    half = 1.96 * x.std(ddof=1) / math.sqrt(x.size) if x.size > 1 else math.nan
    return (float(x.mean()), float(half))


def _nan_stat(values: np.ndarray, fn) -> float:
    finite = values[np.isfinite(values)]
    return float(fn(finite)) if finite.size else math.nan


@dataclass(frozen=True)
class Summary:
    """Aggregate metrics of a set of episodes; the JSON keys of ``drive-il eval --json``.

    ``episodes`` counts every episode driven, ``errors`` those the simulator refused (their
    own column: an error episode is neither safe nor a crash). Every rate and mean is over
    the other ``episodes - errors``, and is NaN when there are none. Speeds and progress are
    means over episodes of per-episode values; decision times are over every decision step.
    ``min_ttc_s`` is the median over episodes of each episode's minimum time-to-collision (capped).
    Progress stops counting where the ego went off its route (:func:`route_progress_m`);
    ``destination_rate`` is the share of episodes in which the ego reached a lane leading to its
    destination (``road.ego_destination``: the exit taken), NaN in scenarios without one.
    """

    scenario: str
    policy: str
    episodes: int
    errors: int
    steps: int
    collision_rate: float
    collision_rate_ci95: tuple[float, float]
    offroad_rate: float
    error_rate: float
    mean_speed_mps: float
    mean_speed_ci95_mps: float
    progress_m: float
    mean_return: float
    min_ttc_s: float
    jerk_mps3: float
    lane_changes_per_min: float
    decision_ms_mean: float
    decision_ms_p95: float
    destination_rate: float = math.nan
    destination_rate_ci95: tuple[float, float] = (math.nan, math.nan)

    def to_json(self) -> dict:
        """Every field by name, NaN (and an interval of NaNs) as None: JSON has no NaN."""
        return {k: _jsonable(v) for k, v in asdict(self).items()}


def _jsonable(value):
    if isinstance(value, tuple | list):
        return [_jsonable(v) for v in value]
    return None if isinstance(value, float) and not math.isfinite(value) else value


def _mean(values: Sequence[float]) -> float:
    return float(np.mean(values)) if len(values) else math.nan


def summarize(records: Sequence[EpisodeRecord]) -> Summary:
    """The :class:`Summary` of ``records``: error episodes counted apart, left out of every rate."""
    if not records:
        raise ValueError("summarize() needs at least one episode")
    driven = completed(records)
    n = len(driven)
    collisions = sum(r.outcome is Outcome.COLLISION for r in driven)
    mean_speed, speed_half = mean_ci95([float(r.speed_mps.mean()) for r in driven])
    decision_ms = np.concatenate([r.decision_ms for r in driven]) if driven else np.zeros(0)
    reached, trials = destination_reached(driven)
    return Summary(
        scenario=records[0].scenario,
        policy=records[0].policy,
        episodes=len(records),
        errors=len(records) - n,
        steps=int(sum(r.steps for r in records)),
        collision_rate=collisions / n if n else math.nan,
        collision_rate_ci95=wilson_interval(collisions, n),
        offroad_rate=_mean([bool(r.offroad.any()) for r in driven]),
        error_rate=(len(records) - n) / len(records),
        mean_speed_mps=mean_speed,
        mean_speed_ci95_mps=speed_half,
        progress_m=_mean([episode_progress_m(r) for r in driven]),
        mean_return=_mean([r.reward.sum() for r in driven]),
        min_ttc_s=float(np.median([r.ttc_s.min() for r in driven])) if driven else math.nan,
        jerk_mps3=_nan_stat(
            np.array([mean_abs_jerk_mps3(r.speed_mps, r.decision_dt_s) for r in driven]), np.mean
        ),
        lane_changes_per_min=_mean(
            [
                lane_changes_per_min(r.lane_segment, r.lane_index, float(r.time_s[-1] - r.time_s[0]))
                for r in driven
            ]
        ),
        decision_ms_mean=_nan_stat(decision_ms, np.mean),
        decision_ms_p95=_nan_stat(decision_ms, lambda x: np.percentile(x, 95)),
        destination_rate=reached / trials if trials else math.nan,
        destination_rate_ci95=wilson_interval(reached, trials),
    )
