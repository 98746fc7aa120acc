"""The ``student:`` section: the network a student is, and how it is fitted to the expert's labels.

Kept apart from :mod:`drive_il.config` (which re-exports these names) so that the student's settings live
together; what they mean in code is :mod:`drive_il.learning.bc` and :mod:`drive_il.learning.features`.
"""

from __future__ import annotations

import enum
import re

from pydantic import Field, field_validator

from drive_il.config_seeds import MAX_SEED, _Frozen


class FeatureMap(enum.StrEnum):
    """A student's fixed map from its sensor's array to the network's input (:mod:`drive_il.learning.features`)."""

    RAW = "raw"
    LANE_SLOTS = "lane_slots"
    HELD_LANE_SLOTS = "held_lane_slots"
    """Lane slots held over one missed detection (``features.hold``): the student's one-step memory."""
    HELD2_LANE_SLOTS = "held2_lane_slots"
    """Lane slots held over two missed detections in a row: a two-step memory."""
    ALIGNED_LANE_SLOTS = "aligned_lane_slots"
    """Lane slots held over one missed detection, the remembered frame's cars re-banded by the ego's own lane
    change since (``features.lane_shift``): after a lane change the held slots describe the lanes the ego is
    now beside, not the ones it left."""
    HELD_WIDE_SLOTS = "held_wide_lane_slots"
    """Held lane slots two lanes to each side, each with the car's lateral approach speed (``features.WIDE``):
    a lane change meets a car that changes into the same lane from two lanes away."""
    TRACKED_LANE_SLOTS = "tracked_lane_slots"
    """Lane slots of a tracker's object list over the last two frames (``features.track``): a car detected
    again continues its track, a missed one coasts at its relative velocity for a frame. Needs
    ``decision_hz: 1`` (the tracker predicts over one second)."""


def _optional_probability(description: str):
    """A setting in (0, 1) that may be left out (None: the setting it stands in for applies)."""
    return Field(default=None, gt=0, lt=1, description=description)


class EnsembleVeto(enum.StrEnum):
    """How an ensemble's members' collision probabilities veto an action (``student.ensemble_veto``)."""

    MEAN = "mean"
    """The members' mean probability above the threshold vetoes."""
    MAX = "max"
    """Any member's probability above the threshold vetoes: the most cautious member speaks for all."""


FINAL_OVERRIDES = {
    "ensemble": "final_ensemble",
    "safety_threshold": "final_safety_threshold",
    "lane_change_threshold": "final_lane_change_threshold",
}
"""The settings :meth:`StudentConfig.for_final` replaces, each by its ``final_*`` field where that is set."""


class StudentConfig(_Frozen):
    """The student network and how it is fitted (maximum likelihood on the expert's labels)."""

    hidden: tuple[int, ...] = Field(default=(128, 128), description="hidden layer widths of the MLP")
    features: FeatureMap | None = Field(
        default=None,
        description="the feature map before the network; default: tracked lane slots for the kinematics "
        "object list at decision_hz 1 (held lane slots at other rates), the raw array for the other sensors",
    )
    epochs: int = Field(default=60, ge=1, le=10000, description="maximum passes over the data")
    batch_size: int = Field(default=256, ge=1, le=65536)
    learning_rate: float = Field(default=3e-3, gt=0, le=1)
    weight_decay: float = Field(default=1e-4, ge=0, le=1)
    patience: int = Field(
        default=8, ge=1, le=1000, description="epochs without validation improvement before stopping"
    )
    validation_fraction: float = Field(default=0.2, ge=0, lt=1, description="share of episodes held out")
    refit: bool = Field(
        default=False,
        description="after early stopping, train a fresh network on every episode (the held-out ones too) "
        "for the epoch count the held-out episodes chose: all the labels, at twice the training time "
        "(no effect without held-out episodes)",
    )
    seed: int = Field(default=0, ge=0, le=MAX_SEED)
    device: str = Field(default="cpu", description="torch device: cpu, cuda, cuda:N or mps")
    safety_head: bool = Field(
        default=True,
        description="meta-actions: also learn which actions the expert predicts to collide, and veto them",
    )
    safety_weight: float = Field(
        default=10.0,
        ge=0,
        le=100,
        description="weight of the safety head's loss (10 vs 3: 2.5% vs 4.0% collisions at threshold 0.03, "
        "200 validation episodes, same data)",
    )
    safety_threshold: float = Field(
        default=0.05,
        gt=0,
        lt=1,
        description="veto an action whose predicted collision probability exceeds this "
        "(0.05 was chosen on train-range seeds 5000-5199, never on evaluation seeds)",
    )
    ensemble: int = Field(
        default=1,
        ge=1,
        le=8,
        description="networks per student, trained on the same data with network seeds seed, seed+1, ...; "
        "it drives on their mean action and collision probabilities (meta-actions only)",
    )
    final_ensemble: int | None = Field(
        default=None,
        ge=1,
        le=8,
        description="networks in a job's final students (the last DAgger round's and BC's at the full label "
        "budget), trained as ensemble trains them; the earlier rounds' students, which only drive the "
        "roll-outs, keep ensemble (default: ensemble)",
    )
    decisive_weight: float = Field(
        default=2.0,
        ge=0,
        le=100,
        description="extra likelihood weight on decisive states, where the expert's plans say some actions "
        "collide and others do not: the decisions a crash comes from",
    )
    ensemble_veto: EnsembleVeto = Field(
        default=EnsembleVeto.MEAN,
        description="how an ensemble's members veto an action: mean (their mean collision probability above "
        "safety_threshold) or max (any member's above it)",
    )
    final_safety_threshold: float | None = _optional_probability(
        "the final students' veto threshold (with final_ensemble: the ensembles'); the round students, which "
        "drive the roll-outs, keep safety_threshold (default: safety_threshold); without a lane_change_threshold "
        "or final_lane_change_threshold it is the final students' lane changes' threshold too"
    )
    lane_change_threshold: float | None = _optional_probability(
        "the veto threshold of LANE_LEFT and LANE_RIGHT, where it is not safety_threshold (which then vetoes "
        "IDLE, FASTER and SLOWER)"
    )
    final_lane_change_threshold: float | None = _optional_probability(
        "the final students' lane_change_threshold (default: lane_change_threshold)"
    )
    sensor_draws: int = Field(
        default=1,
        ge=1,
        le=16,
        description="train on every labelled state seen through this many draws of the sensor: the logged "
        "observation and sensor_draws - 1 fresh draws of the sensor's noise and dropouts on the logged world "
        "(the expert labels the world, so no expert time); 1: the logged observations only. For the students of "
        "drive-il run, dagger and train; the theory experiments train on the logged observations",
    )

    def for_final(self) -> StudentConfig:
        """These settings for a job's final students: ``final_ensemble`` networks and the
        ``final_safety_threshold`` and ``final_lane_change_threshold`` veto, where they are set.

        Why only those: on one run's fixed labels, three networks drove with half the collisions of one,
        while the data a job collects comes from its round students, which then need not cost three times
        the training (README, status).
        """
        update = {}
        for field, final in FINAL_OVERRIDES.items():
            value = getattr(self, final)
            if value is not None and value != getattr(self, field):
                update[field] = value
        return self.model_copy(update=update) if update else self

    @field_validator("device")
    @classmethod
    def _torch_device(cls, v: str) -> str:
        """Checked here, not when training starts: torch's own refusal is a traceback listing 20 device kinds."""
        if not re.fullmatch(r"cpu|cuda(:[0-9]+)?|mps", v):
            raise ValueError(f"{v!r} is not a torch device: cpu, cuda, cuda:N or mps")
        return v

    @field_validator("hidden")
    @classmethod
    def _widths(cls, v: tuple[int, ...]) -> tuple[int, ...]:
        if not v or min(v) < 1 or max(v) > 4096:
            raise ValueError("hidden must list one or more widths between 1 and 4096")
        return v
