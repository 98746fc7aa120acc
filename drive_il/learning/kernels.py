"""A driving student's decision as one C call: sensor array in, head outputs or action out.

The arithmetic lives in ``_kernels.c`` (built by ``pip install``), which says why it is C: inside
the roll-out loop each decision finds cold caches, and numba's dispatch of the seven arguments its
kernels took cost as much as an empty call with them (8.6 us of a 19.6 us decision). The C kernel
holds the weights and the remembered frames itself, so a decision passes one argument.

:func:`make_kernel` builds one from a student's folded float32 layers. It computes what
:func:`~drive_il.learning.features.lane_slots`, :func:`~drive_il.learning.features.hold` (or
:func:`~drive_il.learning.features.track`) and the batch
MLP compute, in the same order of float64 feature arithmetic; the float32 matrix products may round
differently from BLAS in the last bit (tests check that the driving path and the batch path choose the
same actions).

Layouts:

- ``flat``: float32, every layer's ``(in, out)`` weight matrix (row-major) then its ``(out,)`` bias,
  layer after layer, the normalisation folded into the first layer;
- ``dims``: int64 ``(layers + 1,)``, the input width, the hidden widths, the output width.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from drive_il.learning._kernels import Kernel
from drive_il.learning.features import LAYOUTS, NARROW, FeatureMap, tracks

SLOT_INPUTS = NARROW.inputs
"""Width of the (narrow) lane-slot feature vector."""


def pack_layers(layers: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """``(flat, dims)`` of ``[(W (in, out), b (out,)), ...]`` float32 layers (the module docstring's layout)."""
    flat = np.concatenate([part.astype(np.float32).ravel() for w, b in layers for part in (w, b)])
    dims = np.array([layers[0][0].shape[0], *(b.shape[0] for _, b in layers)], np.int64)
    return flat, dims


def risk_limit(threshold: float | None) -> float:
    """The collision logit above which an action is vetoed; +inf (nothing vetoed) without a threshold."""
    return math.inf if threshold is None else math.log(threshold / (1.0 - threshold))


def make_kernel(
    networks: Sequence[list[tuple[np.ndarray, np.ndarray]]],
    *,
    features: FeatureMap,
    choices: Sequence[object] = (),
    safety_threshold: float | Sequence[float] | None = None,
    risk_max: bool = False,
) -> Kernel:
    """A C kernel that drives these networks: one, or an ensemble of networks with the same widths.

    ``choices``: for a meta-action student, what ``Kernel.choose`` returns for each meta-action index
    (the logits come first, then as many collision logits with a safety head); empty for a continuous
    student, which reads ``Kernel.outputs(observation, out)``. ``Kernel.reset()`` starts an episode
    (the held lane slots forget the frames they remember); a copy of a kernel starts one too. An
    ensemble's outputs are :func:`~drive_il.learning.veto.combine_members` of its networks' (with
    ``risk_max``, as with ``EnsembleVeto.MAX``: the members' highest collision logits).
    ``safety_threshold``: one for every meta-action, or one per meta-action (in ``choices``' order).
    """
    packed = [pack_layers(layers) for layers in networks]
    flat, dims = np.concatenate([f for f, _ in packed]), packed[0][1]
    if any(not np.array_equal(d, dims) for _, d in packed):
        raise ValueError("an ensemble's networks must have the same widths")
    layout = LAYOUTS.get(features)
    per_action = safety_threshold is not None and np.ndim(safety_threshold) > 0
    limits = [risk_limit(float(t)) for t in safety_threshold] if per_action else []
    if per_action and len(limits) != len(choices):
        raise ValueError(f"{len(limits)} thresholds for {len(choices)} meta-actions")
    return Kernel(
        flat.tobytes(), dims.tobytes(), layout.half_bands if layout else 0, bool(layout and layout.lateral),
        layout.memory if layout else 0, len(choices), max(limits) if per_action else risk_limit(safety_threshold),
        tuple(choices) if choices else None, len(packed), bool(layout and layout.aligned), tracks(features), risk_max,
        *((np.asarray(limits, np.float64).tobytes(),) if per_action else ()),
    )  # fmt: skip
