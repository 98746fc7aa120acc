"""A driving student's decision as compiled code (numba): sensor array in, head outputs or action out.

Why compiled: at batch size 1 a decision is a few hundred arithmetic operations spread over
dozens of interpreter and numpy calls, and inside the roll-out loop each of those calls finds
cold caches (the simulator ran in between). Measured on the default scenario's final student
(lane slots held over one frame, MLP 128x128, safety veto), serially, episode by episode
(:mod:`drive_il.evaluation.decision_time`): the plain Python and numpy path took 48-52 us per
decision, one call into these kernels 27-29 us, and a policy that returns a constant action
11-13 us (the loop's own floor). The kernels compute what :func:`~drive_il.learning.features.lane_slots`,
:func:`~drive_il.learning.features.hold` and the batch MLP compute, in the same order of
float64 feature arithmetic; the float32 matrix products may round differently from BLAS in the
last bit (tests check that the driving path and the batch path choose the same actions).

Layouts, shared with :class:`~drive_il.learning.students.Student`:

- ``flat``: float32, every layer's ``(in, out)`` weight matrix (row-major) then its ``(out,)`` bias,
  layer after layer, the normalisation folded into the first layer;
- ``dims``: int64 ``(layers + 1,)``, the input width, the hidden widths, the output width;
- ``memory``: float64 ``(F + 1,)``, the last frame's lane-slot features and, last, 1.0 once a frame
  has been seen since the episode started (0.0 after a reset).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from drive_il.learning.features import CAR_LENGTH_M, EGO_FEATURES, LANE_WIDTH_M, NO_GAP_M, PER_SLOT, SLOTS

SLOT_INPUTS = EGO_FEATURES + PER_SLOT * SLOTS
"""Width of the lane-slot feature vector."""


@njit(cache=True)
def lane_slots_into(observation, memory, held, x):  # pragma: no cover  (compiled; tested through its callers)
    """``x[:SLOT_INPUTS]`` <- the lane slots of one ``(1+K, 5)`` observation; ``memory`` <- this frame's.

    With ``held``, a slot whose car was closer in the previous frame keeps that frame's reading
    (:func:`~drive_il.learning.features.hold`); slot ``k`` is band ``k // 2 - 1``, ahead when ``k`` is even.
    """
    centre = np.full(SLOTS, np.inf)
    closing = np.zeros(SLOTS)
    for row in range(1, observation.shape[0]):
        if np.float64(observation[row, 0]) <= 0.5:
            continue
        dx = np.float64(observation[row, 1])
        band = np.rint(np.float64(observation[row, 2]) / LANE_WIDTH_M)
        if band < -1.0 or band > 1.0:
            continue
        dvx = np.float64(observation[row, 3])
        if dx > 0.0:
            k, distance, closes = 2 * int(band) + 2, dx, -dvx
        else:
            k, distance, closes = 2 * int(band) + 3, -dx, dvx
        if distance < centre[k]:
            centre[k], closing[k] = distance, closes
    current = np.empty(SLOT_INPUTS)
    for i in range(EGO_FEATURES):
        current[i] = np.float64(observation[0, i])
    for k in range(SLOTS):
        o = EGO_FEATURES + PER_SLOT * k
        if centre[k] == np.inf:
            current[o : o + PER_SLOT] = 0.0
            current[o] = NO_GAP_M
            continue
        gap, closes = centre[k] - CAR_LENGTH_M, closing[k]
        current[o] = gap
        current[o + 1] = closes
        current[o + 2] = max(closes, 0.0) / max(gap, 0.5)
        current[o + 3] = 1.0 / (1.0 + gap) if gap > 0.0 else 1.0
        current[o + 4] = 0.0 if gap >= 0.0 else (1.0 if gap <= -CAR_LENGTH_M else -gap / CAR_LENGTH_M)
    seen = memory[SLOT_INPUTS] > 0.5
    for i in range(SLOT_INPUTS):
        x[i] = np.float32(current[i])
    if held and seen:
        for k in range(SLOTS):
            o = EGO_FEATURES + PER_SLOT * k
            if memory[o] < current[o]:
                for j in range(o, o + PER_SLOT):
                    x[j] = np.float32(memory[j])
    memory[:SLOT_INPUTS] = current
    memory[SLOT_INPUTS] = 1.0


@njit(cache=True)
def mlp_into(x, flat, dims, out):  # pragma: no cover
    """``out`` <- the MLP's head outputs for one input ``x`` (tanh between layers, none after the last)."""
    h = x
    offset = 0
    layers = dims.shape[0] - 1
    for layer in range(layers):
        n_in, n_out = dims[layer], dims[layer + 1]
        w = flat[offset : offset + n_in * n_out].reshape(n_in, n_out)
        offset += n_in * n_out
        y = out if layer == layers - 1 else np.empty(n_out, np.float32)
        y[:] = flat[offset : offset + n_out]
        offset += n_out
        for i in range(n_in):
            hi = h[i]
            for j in range(n_out):
                y[j] += hi * w[i, j]
        if layer < layers - 1:
            for j in range(n_out):
                y[j] = np.tanh(y[j])
        h = y


@njit(cache=True)
def meta_choice(out, actions, risk_limit):  # pragma: no cover
    """The meta-action index: the best logit among actions whose risk logit is <= ``risk_limit``.

    ``out`` holds ``actions`` logits, then as many collision logits when the net has a safety head
    (:func:`~drive_il.learning.students.veto`); when every action is vetoed, the least risky one.
    The first of equal logits wins, as in ``argmax``.
    """
    if out.shape[0] == actions:
        best = 0
        for k in range(1, actions):
            if out[k] > out[best]:
                best = k
        return best
    best = -1
    for k in range(actions):
        if out[actions + k] <= risk_limit and (best < 0 or out[k] > out[best]):
            best = k
    if best < 0:
        best = 0
        for k in range(1, actions):
            if out[actions + k] < out[actions + best]:
                best = k
    return best


@njit(cache=True)
def slot_meta_action(observation, memory, held, flat, dims, actions, risk_limit):  # pragma: no cover
    """The default student's whole decision in one call: lane slots, MLP, veto; the meta-action index."""
    x = np.empty(SLOT_INPUTS, np.float32)
    lane_slots_into(observation, memory, held, x)
    out = np.empty(dims[dims.shape[0] - 1], np.float32)
    mlp_into(x, flat, dims, out)
    return meta_choice(out, actions, risk_limit)


@njit(cache=True)
def slot_outputs(observation, memory, held, flat, dims):  # pragma: no cover
    """Head outputs ``(out,)`` of a lane-slot student for one observation (continuous actions)."""
    x = np.empty(SLOT_INPUTS, np.float32)
    lane_slots_into(observation, memory, held, x)
    out = np.empty(dims[dims.shape[0] - 1], np.float32)
    mlp_into(x, flat, dims, out)
    return out


@njit(cache=True)
def raw_outputs(x, flat, dims):  # pragma: no cover
    """Head outputs ``(out,)`` of a student that reads its sensor's flattened array."""
    out = np.empty(dims[dims.shape[0] - 1], np.float32)
    mlp_into(x, flat, dims, out)
    return out


def pack_layers(layers: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """``(flat, dims)`` of ``[(W (in, out), b (out,)), ...]`` float32 layers (the module docstring's layout)."""
    flat = np.concatenate([part.astype(np.float32).ravel() for w, b in layers for part in (w, b)])
    dims = np.array([layers[0][0].shape[0], *(b.shape[0] for _, b in layers)], np.int64)
    return flat, dims


def risk_limit(threshold: float | None) -> float:
    """The collision logit above which an action is vetoed; +inf (nothing vetoed) without a threshold."""
    return math.inf if threshold is None else math.log(threshold / (1.0 - threshold))
