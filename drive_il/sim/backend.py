"""The one interface every simulator backend implements.

Sensors, experts, learners and the runner talk to a :class:`Backend` and to the
:class:`~drive_il.sim.world.World` it returns, never to highway-env or libsumo,
so the same code drives both simulators.
"""

from __future__ import annotations

import abc
import enum
from dataclasses import dataclass

import numpy as np

from drive_il.sim.actions import Action, ActionSpace, ContinuousAction, MetaAction
from drive_il.sim.world import World


class EgoDriver(enum.Enum):
    """Who produces the ego's controls after a reset."""

    EXTERNAL = "external"
    """A policy passes an action to every :meth:`Backend.step`."""
    NATIVE = "native"
    """The simulator's own driver model drives the ego (IDM/MOBIL in highway-env); ``step(None)``."""


class EventKind(enum.StrEnum):
    """Something that happened to the ego during a step."""

    COLLISION = "collision"
    OFFROAD = "offroad"
    TIME_LIMIT = "time_limit"
    """The scenario's duration elapsed."""
    TASK_END = "task_end"
    """The environment ended the episode on its own terms (the merge ramp passed, for example)."""
    EMERGENCY_BRAKE = "emergency_brake"
    """SUMO: a vehicle near the ego braked harder than its maximum comfortable deceleration."""
    TELEPORT = "teleport"
    """SUMO: a jammed vehicle was teleported ahead (only with a time_to_teleport_s >= 0)."""
    LEFT_NETWORK = "left_network"
    """SUMO: the ego left the network other than by finishing its route (driven off its edges)."""
    DESTINATION = "destination"
    """The ego reached a lane that leads to its destination (``road.ego_destination``) with no further
    lane change: the exit lane taken, the main road merged onto. Once per episode; not terminal."""
    OFF_ROUTE = "off_route"
    """The ego can no longer reach its destination (it drove past its exit). Once; not terminal:
    progress stops counting here (:func:`drive_il.evaluation.metrics.episode_progress_m`)."""


TERMINAL_EVENTS = frozenset(
    {EventKind.COLLISION, EventKind.TIME_LIMIT, EventKind.TASK_END, EventKind.LEFT_NETWORK}
)


@dataclass(frozen=True)
class Event:
    kind: EventKind
    time_s: float
    detail: str = ""


@dataclass(frozen=True, eq=False)
class StepResult:
    """What one decision step produced.

    Attributes:
        world: the privileged world after the step.
        reward: the backend's own reward, kept only as a reference metric.
        events: what happened during the step, in order.
        done: the episode is over; :meth:`Backend.step` must not be called again before a reset.
        executed: the control that actually ran: the policy's action, or for a native
            driver the acceleration and steering its model applied at the step's start.
        substeps: the worlds after each physics step of the decision but the last (that one is
            ``world``), in order: ``simulation_hz / decision_hz - 1`` of them on highway-env,
            ``steps_per_decision - 1`` on SUMO (fewer when SUMO ends the decision early, at a
            collision or when the ego leaves). Their ``step`` is this decision's index, their
            ``time_s`` the physics step's. Empty unless asked (:meth:`Backend.record_substeps`):
            building a world per physics step is not free, and nothing but animations needs them.
    """

    world: World
    reward: float
    events: tuple[Event, ...]
    done: bool
    executed: Action
    substeps: tuple[World, ...] = ()


class Backend(abc.ABC):
    """A simulator with one ego vehicle, reset by seed and stepped one decision at a time.

    Implementations must be deterministic: the same seed and actions give the
    same sequence of worlds, bit for bit where the simulator allows.
    """

    @property
    @abc.abstractmethod
    def action_space(self) -> ActionSpace: ...

    @property
    @abc.abstractmethod
    def decision_dt_s(self) -> float:
        """Simulated time between two decisions [s]."""

    @abc.abstractmethod
    def reset(self, seed: int, *, ego_driver: EgoDriver = EgoDriver.EXTERNAL) -> World:
        """Start a new episode from ``seed`` and return its first world."""

    @abc.abstractmethod
    def step(self, action: Action | None) -> StepResult:
        """Advance one decision step; ``action`` is None exactly when the ego is driven natively."""

    def record_substeps(self, on: bool) -> None:
        """From the next :meth:`step` on, fill (or stop filling) :attr:`StepResult.substeps`.

        Off by default. Asking must not change the simulation: the decision worlds with sub-steps
        on are bit for bit those without; clones start with it off. A backend that cannot report them
        raises ``NotImplementedError``.
        """
        if on:
            raise NotImplementedError(f"{type(self).__name__} cannot report physics sub-steps")

    @abc.abstractmethod
    def world(self) -> World:
        """The current privileged world."""

    @abc.abstractmethod
    def clone(self) -> Backend:
        """An independent copy in the same state: stepping it leaves this one untouched.

        This is how planners and AggreVaTe use the simulator as an exact model.
        """

    @abc.abstractmethod
    def render(self) -> np.ndarray:
        """An RGB frame ``(H, W, 3)`` uint8 of the current state."""

    @abc.abstractmethod
    def close(self) -> None: ...

    @property
    @abc.abstractmethod
    def version(self) -> str:
        """Simulator name and version, recorded in logs."""

    def __enter__(self) -> Backend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def check_action(space: ActionSpace, action: Action | None, driver: EgoDriver) -> None:
    """Raise ``TypeError`` when ``action`` does not belong to ``space`` (a programming error)."""
    if driver is EgoDriver.NATIVE:
        if action is not None:
            raise TypeError("the ego is driven natively: step(None)")
        return
    expected = MetaAction if space is ActionSpace.DISCRETE_META else ContinuousAction
    if not isinstance(action, expected):
        raise TypeError(f"{space.value} expects a {expected.__name__}, got {action!r}")
