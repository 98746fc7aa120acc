"""A receding-horizon planner over the privileged world.

Each decision, top to bottom:

1. project the :class:`~drive_il.sim.world.World` into the ego's lane frame (:mod:`.frame`);
2. generate candidate ego motions: every sequence of ``depth`` meta-actions, driven by a model
   of how the ego's controllers execute them (:mod:`.candidates`);
3. predict the traffic around every candidate at once with IDM, plus a second hypothesis for
   every vehicle MOBIL expects to change lane (:mod:`.prediction`);
4. score each candidate with normalised cost terms (:mod:`.costs`) and their weights;
5. return the cheapest candidate's first action, its predicted path and the cost breakdown.

Only the first action is executed; the next decision plans again from the new world.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, fields

import numpy as np

from drive_il.config import ExpertConfig, TaskCost
from drive_il.experts.candidates import MetaActionController, Road, meta_action_sequences, speed_index
from drive_il.experts.costs import CostTerms, cost_terms
from drive_il.experts.frame import lane_frame
from drive_il.experts.prediction import (
    mobil_targets,
    simulate,
    with_lane_change_hypotheses,
    within_reach,
)
from drive_il.sim.actions import MetaAction
from drive_il.sim.world import EGO_INDEX, World

ACCEL_LIMIT_MPS2 = 10.0
"""Bound on the modelled ego acceleration response [m/s^2]."""
MIN_MANOEUVRE_S = 1.0
"""Shortest time a planned meta-action is held [s]: at a 5 Hz control rate three 0.2 s
manoeuvres would not look far enough ahead, so each spans at least a second."""


@dataclass(frozen=True)
class CostBreakdown:
    """The chosen candidate's weighted cost terms and their sum (what the expert paid to avoid)."""

    terms: tuple[tuple[str, float], ...]
    total: float

    def as_dict(self) -> dict[str, float]:
        return dict(self.terms)


@dataclass(frozen=True, eq=False)
class Plan:
    """What the planner decided and why.

    Attributes:
        times_s: ``(T+1,)`` prediction times from now [s].
        path_m: ``(T+1, 2)`` the chosen candidate's predicted ego positions, world frame [m].
        speed_mps: ``(T+1,)`` its predicted speeds [m/s].
        target_lane: lane index in the ego's segment the plan steers to first.
        target_speed_mps: speed the plan tracks first [m/s].
        first_accel_mps2: the plan's acceleration now [m/s^2] (what a continuous controller applies).
        sequence: the meta-actions of the chosen candidate (discrete), else empty.
        costs: the chosen candidate's cost breakdown.
        candidates: how many candidates were scored.
        predicted_collision: whether even the best candidate is predicted to collide.
    """

    times_s: np.ndarray
    path_m: np.ndarray
    speed_mps: np.ndarray
    target_lane: int
    target_speed_mps: float
    first_accel_mps2: float
    sequence: tuple[MetaAction, ...]
    costs: CostBreakdown
    candidates: int
    predicted_collision: bool
    action_costs: tuple[float, ...] = ()
    """Best total cost among the candidates starting with each meta-action, by ``MetaAction`` value."""
    action_collides: tuple[bool, ...] = ()
    """Whether even the best candidate starting with each meta-action is predicted to collide."""

    def judges(self, action: MetaAction) -> tuple[float, bool]:
        """(best cost, predicted collision) of plans that start with ``action``: the takeover gate's view."""
        return self.action_costs[int(action)], self.action_collides[int(action)]

    def arrays(self) -> dict[str, np.ndarray]:
        """Every field as an array by name, each cost term on its own: what two plans are compared by."""
        out = {f.name: np.asarray(getattr(self, f.name)) for f in fields(self) if f.name != "costs"}
        out["sequence"] = np.array([int(a) for a in self.sequence], dtype=int)
        out.update({f"costs.{name}": np.asarray(value) for name, value in self.costs.terms})
        out["costs.total"] = np.asarray(self.costs.total)
        return out


# --------------------------------------------------------------------------- the planner


def lane_changes(start_lane: int, lane: np.ndarray) -> np.ndarray:
    """``(R,)`` how often each roll-out row's target lane ``(R, T+1)`` changes, from ``start_lane`` on."""
    starts = np.concatenate([np.full((lane.shape[0], 1), start_lane), lane], axis=1)
    return (np.diff(starts, axis=1) != 0).sum(axis=1)


def decide(totals: np.ndarray, first_actions: np.ndarray, *, margin: float) -> int:
    """Index of the chosen candidate: the cheapest, unless an IDLE-first one is within ``margin``.

    Many decisions are near-ties (change lane now or in a second); the argmin then flips on
    cost differences far below anything a student's sensor can resolve, and its labels look
    like noise. A margin makes the expert decisive: it acts only for a clear gain.
    """
    best = int(np.argmin(totals))
    if margin <= 0:
        return best
    idle = np.flatnonzero(first_actions == int(MetaAction.IDLE))
    if idle.size == 0:
        return best
    keep = int(idle[np.argmin(totals[idle])])
    return keep if totals[keep] - totals[best] <= margin else best


class Planner:
    """Scores candidates in one vectorised pass; stateless, so equal inputs give equal plans."""

    def __init__(self, *, config: ExpertConfig, decision_dt_s: float, cost: TaskCost | None = None) -> None:
        """``cost``: the task cost's weights and references (the scenario's ``cost:``; None: its defaults)."""
        self.config = config
        self.cost = cost or TaskCost()
        self.manoeuvre_s = max(decision_dt_s, MIN_MANOEUVRE_S)
        self._sequences = meta_action_sequences(config.budget.depth)

    @property
    def candidates(self) -> int:
        return int(self._sequences.shape[0])

    def plan(
        self,
        world: World,
        *,
        target_speeds: np.ndarray,
        current_target_speed_mps: float | None = None,
        current_target_lane: int | None = None,
        accel_limit_mps2: float = ACCEL_LIMIT_MPS2,
        tail_floor_mps: float | None = None,
    ) -> Plan:
        """The best meta-action sequence; its first action is the decision.

        The ego's current targets come from the world (highway-env's ``MDPVehicle`` exposes
        them) unless given, as a continuous-control expert that keeps its own must do.
        """
        budget = self.config.budget
        ego_speed = float(world.vehicles.speed_mps[EGO_INDEX])
        frame = lane_frame(
            world,
            horizon_m=(ego_speed + 15.0) * budget.horizon_s,
            route_change_m=self.config.route_change_m,
        )
        current, lane = self._targets_now(
            world,
            target_speeds,
            ego_speed_mps=frame.vx_mps[EGO_INDEX],
            own_lane=frame.ego_target_lane,
            lanes=frame.lanes,
            current_target_speed_mps=current_target_speed_mps,
            current_target_lane=current_target_lane,
        )
        controller = self._controller(
            frame,
            target_speeds=target_speeds,
            current=current,
            lane=lane,
            accel_limit_mps2=accel_limit_mps2,
            tail_floor_mps=tail_floor_mps,
        )
        band = 0.5 * frame.lane_width_m + self.config.lane_band_margin_m
        targets = mobil_targets(frame, world.vehicles.idm, band_m=band)
        targets = np.where(np.isfinite(frame.merge_centre_m), frame.merge_centre_m, targets)
        top = float(target_speeds[-1])
        frame, idm, targets = within_reach(
            frame, world.vehicles.idm, targets, top_speed_mps=top, config=self.config, cost=self.cost
        )
        frame, idm, _ = with_lane_change_hypotheses(frame, idm, targets)
        ego, traffic = simulate(
            frame,
            idm,
            controller,
            target_centre_m=frame.target_centre_m,
            band_m=band,
            steps=budget.steps,
            dt_s=budget.step_s,
            lateral_tau_s=self.config.lateral_tau_s,
        )
        terms = cost_terms(
            frame,
            ego,
            traffic,
            desired_speed_mps=self._desired_speed(target_speeds),
            config=self.config,
            cost=self.cost,
            lane_changes=lane_changes(lane, ego.lane),
        )
        return self._best(
            terms,
            controller.rows,
            path_of=lambda r: frame.to_world(ego.x_m[r], ego.y_m[r]),
            v_mps=ego.v_mps,
            lane=ego.lane,
            v_target_mps=ego.v_target_mps,
            accel_mps2=ego.accel_mps2,
        )

    # ----------------------------------------------------------------- shared by the frames

    def _targets_now(
        self,
        world: World,
        target_speeds: np.ndarray,
        *,
        ego_speed_mps: float,
        own_lane: int,
        lanes: int,
        current_target_speed_mps: float | None,
        current_target_lane: int | None,
    ) -> tuple[float, int]:
        """The speed and lane index the ego tracks now: given, else the world's, else the nearest."""
        current = current_target_speed_mps
        if current is None:
            current = float(world.vehicles.target_speed_mps[EGO_INDEX])
        if not math.isfinite(current):
            current = float(target_speeds[speed_index(np.array(ego_speed_mps), target_speeds)])
        lane = own_lane if current_target_lane is None else current_target_lane
        return current, int(np.clip(lane, 0, lanes - 1))

    def _controller(
        self,
        road: Road,
        *,
        target_speeds: np.ndarray,
        current: float,
        lane: int,
        accel_limit_mps2: float,
        tail_floor_mps: float | None,
    ) -> MetaActionController:
        budget = self.config.budget
        return MetaActionController(
            road,
            budget.depth,
            target_speeds=target_speeds,
            current_target_speed=current,
            current_target_lane=lane,
            boundary_every=round(self.manoeuvre_s / budget.step_s),
            accel_limit_mps2=accel_limit_mps2,
            tail_floor_mps=float(target_speeds[0]) if tail_floor_mps is None else tail_floor_mps,
            config=self.config,
            cost=self.cost,
        )

    def _desired_speed(self, target_speeds: np.ndarray) -> float:
        return self.cost.desired_speed_mps or float(target_speeds[-1])

    def _best(
        self,
        terms: CostTerms,
        rows: np.ndarray,
        *,
        path_of: Callable[[int], np.ndarray],
        v_mps: np.ndarray,
        lane: np.ndarray,
        v_target_mps: np.ndarray,
        accel_mps2: np.ndarray,
    ) -> Plan:
        """The chosen candidate's :class:`Plan`, from the roll-out rows' ``(R, T+1)`` arrays.

        ``rows`` says which row drives each candidate; ``path_of(row)`` is a row's world-frame path.
        """
        totals = terms.total(self.config.weights, self.cost)[rows]
        b = decide(totals, self._sequences[:, 0], margin=self.config.decision_margin)
        r = rows[b]
        weighted = terms.weighted(self.config.weights, self.cost)
        return Plan(
            times_s=np.arange(v_mps.shape[1]) * self.config.budget.step_s,
            path_m=path_of(r),
            speed_mps=v_mps[r].copy(),
            target_lane=int(lane[r, 0]),
            target_speed_mps=float(v_target_mps[r, 0]),
            first_accel_mps2=float(accel_mps2[r, 0]),
            sequence=tuple(MetaAction(int(a)) for a in self._sequences[b]),
            costs=CostBreakdown(
                terms=tuple((name, float(value[r])) for name, value in weighted.items()),
                total=float(totals[b]),
            ),
            candidates=self.candidates,
            predicted_collision=bool(terms.collision[r] > 0),
            **self._per_first_action(totals, terms.collision[rows]),
        )

    def _per_first_action(self, totals: np.ndarray, collision: np.ndarray) -> dict:
        first = self._sequences[:, 0]
        costs, collides = [], []
        for action in MetaAction:
            rows = np.flatnonzero(first == int(action))
            best = rows[np.argmin(totals[rows])]
            costs.append(float(totals[best]))
            collides.append(bool(collision[best] > 0))
        return {"action_costs": tuple(costs), "action_collides": tuple(collides)}
