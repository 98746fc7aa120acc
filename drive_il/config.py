"""Typed, frozen scenario configuration, validated on construction.

A scenario file (``scenarios/*.yaml``) describes one experiment world. It is
parsed with ``yaml.safe_load`` into the pydantic models below: unknown keys
are errors (with a "did you mean"), choices are enums, and cross-field rules
(disjoint seed ranges, frequencies that divide, an action range that is not
empty) are checked at construction, so nothing downstream re-validates or
reads untyped dicts.

Errors never escape as tracebacks: :func:`parse_scenario` (and
:func:`drive_il.scenarios.load_scenario`, which finds and reads a file and adds the
backend's own checks) raise :class:`~drive_il.errors.ConfigError` carrying one
``FILE: path.to.field: what is wrong`` line per problem. This module imports nothing
from the simulators: they import it.
"""

from __future__ import annotations

import difflib
import enum
import hashlib
import itertools
import json
from pathlib import Path
from typing import Any

import yaml
from pydantic import (
    BaseModel,
    Field,
    PrivateAttr,
    ValidationError,
    model_validator,
)

from drive_il.config_cost import TaskCost
from drive_il.config_expert import (  # noqa: F401  (re-exported: the scenario's expert section)
    CostWeights,
    ExpertConfig,
    PlannerBudget,
    PlanningFrame,
    RightOfWay,
)
from drive_il.config_query import MAX_ENTROPY_NATS, QueryFields, QueryMode  # noqa: F401  (re-exported)
from drive_il.config_seeds import MAX_SEED, Seeds, _Frozen
from drive_il.config_sensors import (
    KinematicsSensorConfig,
    LaneSensorConfig,
    LidarSensorConfig,
    OccupancyGridSensorConfig,
    SensorConfig,
    SensorKind,
)
from drive_il.config_student import FeatureMap, StudentConfig
from drive_il.config_sumo import SumoConfig
from drive_il.errors import ConfigError, Problem

DEFAULT_TARGET_SPEEDS_MPS = (20.0, 25.0, 30.0)
"""highway-env's DiscreteMetaAction target speeds [m/s], when the scenario names none."""


class ActionSpace(enum.StrEnum):
    """Which kind of action the ego takes (defined here, a scenario's choice; :mod:`drive_il.sim.actions` re-exports it)."""

    DISCRETE_META = "discrete_meta"
    """highway-env's five meta-actions: the vehicle's own controllers track a lane and a target speed."""
    CONTINUOUS = "continuous"
    """Acceleration [m/s^2] and front-wheel steering angle [rad], applied directly."""


class BackendKind(enum.StrEnum):
    HIGHWAY = "highway"
    SUMO = "sumo"


class Engine(enum.StrEnum):
    """How highway-env is stepped. Both give identical trajectories, bit for bit."""

    FAST = "fast"
    """highway-env's own classes with cached neighbour queries and a contact broad phase
    (``drive_il/sim/fast_highway.py``): several times faster."""
    STOCK = "stock"
    """highway-env exactly as released: the reference the fast engine is checked against."""


class RoadConfig(_Frozen):
    """Road and traffic for the highway-env backend.

    Overrides left out keep the environment's own defaults; an override the
    chosen environment does not have is an error (checked by the backend).
    """

    env_id: str = Field(description="highway-env environment id, e.g. highway-fast-v0")
    lanes: int | None = Field(default=None, ge=1, le=10, description="number of lanes")
    vehicles: int | None = Field(default=None, ge=0, le=500, description="other vehicles")
    density: float | None = Field(default=None, gt=0, le=10, description="traffic density factor")
    duration_s: float = Field(gt=0, le=3600, description="episode length [s]")
    simulation_hz: int = Field(gt=0, le=100, description="physics steps per second [Hz]")
    decision_hz: int = Field(gt=0, le=100, description="policy decisions per second [Hz]")
    engine: Engine = Field(
        default=Engine.FAST, description="fast | stock: how highway-env is stepped (identical trajectories)"
    )
    ego_destination: str | None = Field(
        default=None,
        min_length=1,
        description="a node of the road network the ego's route leads to (highway-env's plan_route_to at "
        "each reset, e.g. exit); None keeps the environment's own route",
    )

    @model_validator(mode="after")
    def _frequencies_divide(self) -> RoadConfig:
        if self.simulation_hz % self.decision_hz:
            raise ValueError(
                f"simulation_hz ({self.simulation_hz}) must be a multiple of decision_hz ({self.decision_hz})"
            )
        return self

    @property
    def decisions_per_episode(self) -> int:
        return round(self.duration_s * self.decision_hz)


class ActionConfig(_Frozen):
    """The ego's action space.

    ``discrete_meta``: LANE_LEFT, IDLE, LANE_RIGHT, FASTER, SLOWER, with the
    target speeds that FASTER/SLOWER step through. ``continuous``: acceleration
    and steering within the given ranges.
    """

    space: ActionSpace
    target_speeds_mps: tuple[float, ...] | None = Field(
        default=None, description="discrete_meta only; None keeps the environment's"
    )
    acceleration_range_mps2: tuple[float, float] = (-5.0, 5.0)
    steering_range_rad: tuple[float, float] = (-0.7853981633974483, 0.7853981633974483)
    longitudinal: bool = Field(
        default=True,
        description="continuous only: False steers only, the simulator holding the speed (lane keeping)",
    )

    @property
    def bounds(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """``(lows, highs)`` of a continuous action, each (acceleration [m/s^2], steering [rad]): the one
        order every layout of it uses (students, the environment's Box, ONNX)."""
        (a_lo, a_hi), (s_lo, s_hi) = self.acceleration_range_mps2, self.steering_range_rad
        return (a_lo, s_lo), (a_hi, s_hi)

    @model_validator(mode="after")
    def _check(self) -> ActionConfig:
        if self.target_speeds_mps is not None:
            if self.space is not ActionSpace.DISCRETE_META:
                raise ValueError("target_speeds_mps applies only to space: discrete_meta")
            speeds = self.target_speeds_mps
            if len(speeds) < 2 or any(b <= a for a, b in itertools.pairwise(speeds)):
                raise ValueError("target_speeds_mps must hold at least two strictly increasing speeds")
        if not self.longitudinal and self.space is not ActionSpace.CONTINUOUS:
            raise ValueError("longitudinal: false applies only to space: continuous")
        for name in ("acceleration_range_mps2", "steering_range_rad"):
            low, high = getattr(self, name)
            if not low < 0 < high:
                raise ValueError(f"{name} must satisfy low < 0 < high, got [{low}, {high}]")
        return self


class BetaSchedule(enum.StrEnum):
    """How the probability that the expert drives an episode's steps decays over DAgger rounds."""

    LINEAR = "linear"
    EXPONENTIAL = "exponential"
    ZERO = "zero"
    """beta = 0 after round 0: the student always drives (the expert still labels)."""


class Gate(enum.StrEnum):
    """When the expert takes the wheel from the student during DAgger roll-outs."""

    NONE = "none"
    SAFETY = "safety"
    DISCREPANCY = "discrepancy"


class LabelMode(enum.StrEnum):
    ALL = "all"
    TAKEOVER_ONLY = "takeover-only"
    """HG-DAgger: learn only from the steps the expert drove after taking over."""


class DAggerConfig(QueryFields):
    """Interactive imitation: rounds, mixing, expert takeover and which states are learned from
    (``query*``: which states the expert is asked to label, :mod:`drive_il.config_query`)."""

    rounds: int = Field(default=4, ge=1, le=100)
    demo_episodes: int = Field(default=40, ge=1, le=100000, description="round-0 expert demonstrations")
    episodes_per_round: int = Field(default=20, ge=1, le=100000)
    beta: BetaSchedule = BetaSchedule.EXPONENTIAL
    beta_decay: float = Field(default=0.5, gt=0, lt=1, description="exponential: beta_k = decay**k")
    gate: Gate = Gate.SAFETY
    label: LabelMode = LabelMode.ALL
    takeover_ttc_s: float = Field(
        default=2.0, gt=0, le=20, description="safety gate: take over below this TTC [s]"
    )
    handback_ttc_s: float = Field(default=4.0, gt=0, le=30, description="hand back only above this TTC [s]")
    min_takeover_steps: int = Field(
        default=2, ge=1, le=1000, description="shortest takeover [decision steps]"
    )
    safe_steps_to_handback: int = Field(
        default=2, ge=1, le=1000, description="safe steps in a row before handing back"
    )
    eval_episodes: int = Field(default=50, ge=1, le=100000, description="evaluation episodes per policy")
    final_eval_episodes: int | None = Field(
        default=None,
        ge=1,
        le=100000,
        description="episodes for the expert and the final BC and DAgger students (default: "
        "eval_episodes); the figures the report's findings rest on",
    )

    @property
    def final_episodes(self) -> int:
        return self.final_eval_episodes if self.final_eval_episodes is not None else self.eval_episodes

    @model_validator(mode="after")
    def _final_at_least_every(self) -> DAggerConfig:
        if self.final_eval_episodes is not None and self.final_eval_episodes < self.eval_episodes:
            raise ValueError(
                f"final_eval_episodes ({self.final_eval_episodes}) must be at least eval_episodes ({self.eval_episodes})"
            )
        return self

    @model_validator(mode="after")
    def _query_fits(self) -> DAggerConfig:
        """One budgeted label per episode at least; HG-DAgger's takeover labels leave nothing to choose."""
        if self.query_budget is not None and self.query_budget < self.episodes_per_round:
            raise ValueError(
                f"query_budget ({self.query_budget}) must be at least episodes_per_round "
                f"({self.episodes_per_round}): one label per episode"
            )
        if self.query is not QueryMode.ALL and self.label is not LabelMode.ALL:
            raise ValueError(
                f"query: {self.query.value} needs label: all (HG-DAgger labels its takeovers only)"
            )
        return self

    @model_validator(mode="after")
    def _hysteresis(self) -> DAggerConfig:
        if self.handback_ttc_s < self.takeover_ttc_s:
            raise ValueError(
                f"handback_ttc_s ({self.handback_ttc_s}) must be at least takeover_ttc_s ({self.takeover_ttc_s})"
            )
        return self


class ExpWeightsConfig(_Frozen):
    """DAgger with exponential weights (Hedge) over a finite class of K students instead of FTL."""

    pool_size: int = Field(
        default=4, ge=2, le=64, description="K students bootstrapped from the demonstrations without --pool"
    )
    learning_rate: float | None = Field(
        default=None, gt=0, le=100, description="eta; default sqrt(8 ln K / T), Hedge's regret-bound rate"
    )
    seed: int = Field(
        default=0, ge=0, le=MAX_SEED, description="seeds the policy draws and the bootstrap resamples"
    )


class AggreVaTeLoss(enum.StrEnum):
    EXPECTED_ADVANTAGE = "expected-advantage"
    """sum_a pi(a|s) A*(s, a): the lecture's loss l_t(a) = A*(s_t, a), in expectation under the student."""
    SOFT_ARGMIN = "soft-argmin"
    """Cross-entropy to softmax(-A*/temperature): cost-sensitive, better conditioned."""


class AggreVaTeConfig(_Frozen):
    """AggreVaTe: the expert's cost-to-go for every action, by roll-outs on simulator clones.

    ``rollout_steps`` must reach a bad action's collision, or the roll-out prices a doomed action as
    safe. Measured on highway (``benchmarks/collision_delay.py``, validation seeds 200000-200011, every
    3rd state of expert episodes, each meta-action then the expert for up to 15 decisions): 52 of 600
    first actions collided, 35 at the action's own decision, 13 one decision later, 4 two later, none
    later, so 3 decisions saw all of them. 6 (twice the longest delay seen, 6 s at 1 Hz) leaves a
    margin for the student's more crowded states while costing 25% less than the former 8 per state.

    ``temperature`` is on the task cost's scale (:mod:`drive_il.config_cost`): with the default weights a
    step that does not collide costs below 0.0091, so differences between safe actions are thousandths.
    At 0.5 the soft-argmin target is nearly uniform over every action that does not collide; at 0.005
    progress and headway differences count. On validation seeds 200000-200049 (highway, equal expert
    compute with DAgger, ``benchmarks/aggrevate_vs_dagger.py``) 0.5 collided in 10/50 and 0.005 in 9/50:
    no measurable difference; 0.005 is chosen for its scale.
    """

    rollout_steps: int = Field(
        default=6, ge=1, le=1000, description="decision steps per roll-out: the action, then the expert"
    )
    query_every_steps: int = Field(
        default=2, ge=1, le=1000, description="estimate the cost-to-go at every k-th visited state"
    )
    loss: AggreVaTeLoss = AggreVaTeLoss.SOFT_ARGMIN
    temperature: float = Field(
        default=0.005,
        gt=0,
        le=100,
        description="soft-argmin: advantage scale [task-cost units: a collision step 1, any other step "
        "below 0.0091 with the default weights, so 0.5 would tell actions apart only by collisions]",
    )


def tracking_rate_problem(decision_hz: int) -> str:
    """Why a tracked student cannot drive at ``decision_hz``: its tracker predicts over one second."""
    return (f"student.features: tracked_lane_slots predicts each car over one second between decisions, "
            f"this scenario decides at {decision_hz} Hz; use decision_hz: 1 or another feature map")  # fmt: skip


class Scenario(_Frozen):
    """One experiment world: simulator, traffic, action space, student sensor, expert, seeds."""

    name: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")
    description: str = Field(min_length=1)
    backend: BackendKind
    road: RoadConfig | None = Field(default=None, description="backend: highway only")
    sumo: SumoConfig | None = Field(default=None, description="backend: sumo only")
    action: ActionConfig
    sensor: SensorConfig = Field(default_factory=KinematicsSensorConfig)
    expert: ExpertConfig = Field(default_factory=ExpertConfig)
    cost: TaskCost = Field(default_factory=TaskCost, description="the task cost the expert minimises")
    student: StudentConfig = Field(default_factory=StudentConfig)
    dagger: DAggerConfig = Field(default_factory=DAggerConfig)
    exp_weights: ExpWeightsConfig = Field(default_factory=ExpWeightsConfig)
    aggrevate: AggreVaTeConfig = Field(default_factory=AggreVaTeConfig)
    seeds: Seeds
    max_consecutive_errors: int = Field(
        default=3,
        ge=1,
        le=100000,
        description="a job stops when this many episodes in a row (in seed order) end in a simulator error",
    )
    _source: str = PrivateAttr(default="")

    @property
    def source(self) -> str:
        """The file this scenario was read from (its name when it was built in code), for error messages."""
        return self._source or self.name

    @model_validator(mode="after")
    def _backend_section(self) -> Scenario:
        """Exactly the chosen backend's section: ``road`` for highway, ``sumo`` for sumo."""
        own, other = ("road", "sumo") if self.backend is BackendKind.HIGHWAY else ("sumo", "road")
        if getattr(self, own) is None:
            raise ValueError(f"{own}: required when backend is {self.backend.value}")
        if getattr(self, other) is not None:
            raise ValueError(
                f"{other}: applies only to backend: {other.replace('road', 'highway')}; remove it"
            )
        return self

    @model_validator(mode="after")
    def _destination_needs_meta_actions(self) -> Scenario:
        """highway-env routes only its controlled vehicles (meta-actions); a continuous ego is a plain one."""
        road = self.road
        if (
            road is not None
            and road.ego_destination is not None
            and self.action.space is not ActionSpace.DISCRETE_META
        ):
            raise ValueError("road.ego_destination: needs action.space: discrete_meta")
        return self

    @model_validator(mode="after")
    def _query_needs_a_categorical_student(self) -> Scenario:
        """Entropy is the categorical head's, risk the safety head's; the continuous expert tracks a plan
        between calls, so skipping its calls would change its labels."""
        query = self.dagger.query
        if query is not QueryMode.ALL and self.action.space is not ActionSpace.DISCRETE_META:
            raise ValueError(f"dagger.query: {query.value} needs action.space: discrete_meta")
        if query is QueryMode.RISKY and not self.student.safety_head:
            raise ValueError("dagger.query: risky needs student.safety_head: true (its risk estimate)")
        return self

    def for_final_students(self) -> Scenario:
        """This scenario with the student settings of a job's final students (``student.final_ensemble``)."""
        student = self.student.for_final()
        return self if student is self.student else self.model_copy(update={"student": student})

    @model_validator(mode="after")
    def _ensembles_average_probabilities(self) -> Scenario:
        """An ensemble averages its members' action and collision probabilities: categorical heads only."""
        for field, networks in (
            ("ensemble", self.student.ensemble),
            ("final_ensemble", self.student.final_ensemble),
        ):
            if networks is not None and networks > 1 and self.action.space is not ActionSpace.DISCRETE_META:
                raise ValueError(f"student.{field}: {networks} needs action.space: discrete_meta")
        return self

    @model_validator(mode="after")
    def _lane_slots_need_the_object_list(self) -> Scenario:
        """Lane slots read the kinematics sensor's rows (presence, dx, dy, dvx, dvy of each car)."""
        features = self.student.features
        if features not in (None, FeatureMap.RAW) and self.sensor.type is not SensorKind.KINEMATICS:
            raise ValueError(
                f"student.features: {features.value} reads the kinematics object list, not a "
                f"{self.sensor.type.value} sensor; use raw"
            )
        if features is FeatureMap.TRACKED_LANE_SLOTS and self.timing.decision_hz != 1:
            raise ValueError(tracking_rate_problem(self.timing.decision_hz))
        return self

    @property
    def desired_speed_mps(self) -> float:
        """v* of the task cost's progress term [m/s]: ``cost.desired_speed_mps``, else the top target speed."""
        return self.cost.desired_speed_mps or float(
            (self.action.target_speeds_mps or DEFAULT_TARGET_SPEEDS_MPS)[-1]
        )

    @property
    def timing(self) -> RoadConfig | SumoConfig:
        """The backend section that holds ``duration_s``, ``decision_hz`` and ``decisions_per_episode``."""
        return self.road if self.road is not None else self.sumo  # type: ignore[return-value]

    def content_hash(self) -> str:
        """sha256 of the whole resolved configuration."""
        return _sha256(self.model_dump(mode="json"))

    def world_hash(self) -> str:
        """sha256 of what shapes the data: simulator, road and traffic, action space, student sensor.

        Logs compare on this one, so that changing a learner setting (epochs, DAgger rounds)
        does not make earlier demonstrations unusable, while changing the world does.
        """
        document = self.model_dump(mode="json", include={"backend", "road", "action", "sensor"})
        if document.get("road") and document["road"].get("ego_destination") is None:
            document["road"].pop("ego_destination", None)  # worlds from before the field hash as they did
        if self.sumo is not None:  # the network and demand files' content, not their paths
            document["sumo"] = self.sumo.fingerprint()
        return _sha256(document)


def _sha256(document: dict) -> str:
    canonical = json.dumps(document, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode()).hexdigest()


# --------------------------------------------------------------------------- parsing


def parse_scenario(text: str, *, source: str) -> Scenario:
    """Parse YAML text into a :class:`Scenario`; ``source`` names the file in errors."""
    try:
        document = yaml.safe_load(text)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        raise ConfigError([Problem(source, "", f"invalid YAML: {where}{exc.problem or exc}")]) from None
    except yaml.YAMLError as exc:
        raise ConfigError([Problem(source, "", f"invalid YAML: {exc}")]) from None
    if document is None:
        raise ConfigError([Problem(source, "", "file is empty")])
    if not isinstance(document, dict):
        raise ConfigError(
            [Problem(source, "", f"expected a mapping of scenario fields, got a {type(document).__name__}")]
        )
    try:
        scenario = Scenario.model_validate(document, context={"base_dir": str(Path(source).parent)})
    except ValidationError as exc:
        raise ConfigError(_problems_from(exc, source, document)) from None
    scenario._source = source
    return scenario


def did_you_mean(word: str, choices: list[str]) -> str:
    close = difflib.get_close_matches(word, choices, n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _model_at(loc: tuple[Any, ...], document: Any) -> type[BaseModel] | None:
    """The pydantic model whose field set applies at ``loc`` (used for "did you mean")."""
    model: type[BaseModel] = Scenario
    node = document
    for part in loc:
        if not isinstance(part, str) or part not in model.model_fields:
            return None
        node = node.get(part) if isinstance(node, dict) else None
        annotation = model.model_fields[part].annotation
        members = [a for a in getattr(annotation, "__args__", ()) if a is not type(None)]
        if len(members) == 1:  # an optional section (road, sumo)
            annotation = members[0]
        if part == "sensor":
            kind = node.get("type", SensorKind.KINEMATICS.value) if isinstance(node, dict) else None
            model = {
                SensorKind.KINEMATICS.value: KinematicsSensorConfig,
                SensorKind.LIDAR.value: LidarSensorConfig,
                SensorKind.OCCUPANCY_GRID.value: OccupancyGridSensorConfig,
                SensorKind.LANE.value: LaneSensorConfig,
            }.get(kind, KinematicsSensorConfig)
        elif isinstance(annotation, type) and issubclass(annotation, BaseModel):
            model = annotation
        else:
            return None
    return model


def _problems_from(exc: ValidationError, source: str, document: dict) -> list[Problem]:
    problems = []
    for err in exc.errors():
        loc = tuple(err["loc"])
        # Discriminated unions insert the tag into the path (sensor.lidar.beams); drop it.
        loc = tuple(
            p for i, p in enumerate(loc) if not (i > 0 and loc[i - 1] == "sensor" and p in _SENSOR_TAGS)
        )
        field = ".".join(str(p) for p in loc)
        kind = err["type"]
        if kind == "extra_forbidden":
            model = _model_at(loc[:-1], document)
            hint = did_you_mean(str(loc[-1]), list(model.model_fields)) if model else ""
            message = f"unknown key{hint}"
        elif kind == "missing":
            message = "required field is missing"
        elif kind == "union_tag_not_found":
            message = f"missing 'type'; expected one of: {', '.join(_SENSOR_TAGS)}"
        elif kind == "union_tag_invalid":
            message = f"unknown sensor type {err['input'].get('type')!r}; expected one of: {', '.join(_SENSOR_TAGS)}"
        elif kind == "enum":
            message = f"{err['input']!r} is not one of: {err['ctx']['expected']}"
        else:
            message = err["msg"].removeprefix("Value error, ")
        problems.append(Problem(source, field, message))
    return problems


_SENSOR_TAGS = tuple(k.value for k in SensorKind)
