"""A student's decision as an ONNX graph: the same arithmetic as :mod:`drive_il.learning.kernels`, in ONNX ops.

Every piece of a decision is expressible in standard ONNX (opset 17), so the graph starts at the
sensor's array, not at a feature vector:

- lane slots (:func:`lane_slot_nodes`): in float64, as the kernel computes them (presence test, lane
  bands by ``Round`` of ``dy / 4 m``, which rounds half to even like ``np.rint``, the nearest car
  ahead and behind per band by ``ArgMin``, whose first-minimum rule is the kernel's strict ``<``);
- the hold: per slot, an earlier frame's reading where its car was closer; or the tracker over the last
  two frames (:func:`track_nodes`), its greedy association unrolled into one ``ArgMin`` per car;
- the MLP in float32, the normalisation folded into the first layer exactly as
  :class:`~drive_il.learning.students.Student` folds it;
- the safety veto (the best logit among actions whose collision logit is at most the limit, compared
  in float64 as the kernel does; the least risky action when all are vetoed), or the continuous head's
  tanh and scaling to physical units.

What may differ from the compiled kernel is the last bit of a float32 matrix product and of ``tanh``
(onnxruntime's own kernels), so logits agree to a tolerance and chosen actions agree except at exact
near-ties (tests measure both on recorded states).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

from drive_il.learning.features import (
    CAR_LENGTH_M,
    GATE_DX_M,
    GATE_DY_M,
    LANE_WIDTH_M,
    NO_GAP_M,
    TRACK_PERIOD_S,
    SlotLayout,
)

OPSET = 17


class Graph:
    """Nodes and constants under fresh names: ``op`` adds one node and returns its output's name."""

    def __init__(self) -> None:
        self.nodes: list[onnx.NodeProto] = []
        self.initializers: list[onnx.TensorProto] = []
        self._names = itertools.count()

    def _fresh(self, stem: str) -> str:
        return f"{stem}_{next(self._names)}"

    def const(self, value, dtype) -> str:
        """A constant tensor (an initializer) of ``value`` as ``dtype``."""
        name = self._fresh("c")
        self.initializers.append(numpy_helper.from_array(np.asarray(value, dtype), name))
        return name

    def op(self, op_type: str, *inputs: str, out: str | None = None, **attrs) -> str:
        name = out if out is not None else self._fresh(op_type.lower())
        self.nodes.append(helper.make_node(op_type, list(inputs), [name], **attrs))
        return name

    def columns(self, x: str, start: int, stop: int, axis: int) -> str:
        """``x[..., start:stop, ...]`` along ``axis``."""
        ints = np.int64
        return self.op(
            "Slice", x, self.const([start], ints), self.const([stop], ints), self.const([axis], ints)
        )

    def where(self, condition: str, a: str, b: str) -> str:
        return self.op("Where", condition, a, b)


def slot_bands(layout: SlotLayout) -> np.ndarray:
    """Per slot (band -1 ahead, band -1 behind, band 0 ahead, ...): its lane band, as the kernel numbers slots."""
    return np.array([b for b in layout.bands for _ in (True, False)], np.float64)


def slot_ahead(layout: SlotLayout) -> np.ndarray:
    return np.array([ahead for _ in layout.bands for ahead in (True, False)])


def _slot_features(g: Graph, found: str, centre_m: str, closing_mps: str) -> str:
    """:func:`~drive_il.learning.features.slot_values` on ``(B, S, 1)`` float64 tensors, as ``(B, S, 5)``."""
    d = np.float64
    zero, one = g.const(0.0, d), g.const(1.0, d)
    gap = g.where(found, g.op("Sub", centre_m, g.const(CAR_LENGTH_M, d)), g.const(NO_GAP_M, d))
    closing = g.where(found, closing_mps, zero)
    inverse_ttc = g.op("Div", g.op("Max", closing, zero), g.op("Max", gap, g.const(0.5, d)))
    proximity = g.where(found, g.op("Div", one, g.op("Add", one, g.op("Max", gap, zero))), zero)
    overlap = g.op("Clip", g.op("Div", g.op("Neg", gap), g.const(CAR_LENGTH_M, d)), zero, one)
    return g.op("Concat", gap, closing, inverse_ttc, proximity, g.where(found, overlap, zero), axis=2)


def lane_slot_nodes(
    g: Graph, observation: str, layout: SlotLayout, shift: str | None = None
) -> tuple[str, str]:
    """``(B, 1+K, 5)`` float32 kinematics observations to float64 ``(ego (B, 5), slots (B, S, per_slot))``.

    All S slots at once: each car's row is matched against every slot's band and side, ``(B, S, K)``,
    and the nearest matching car per slot is found by one ``ArgMin`` over the cars. With
    ``layout.lateral`` each slot ends with its car's ``-sign(dy) * dvy`` (0 in an empty slot).
    ``shift``: ``(B, 1, 1)`` float64 whole lanes subtracted from each row's bands (``features.lane_shift``).
    """
    d = np.float64
    obs = g.op("Cast", observation, to=TensorProto.DOUBLE)
    ego = g.op("Flatten", g.columns(obs, 0, 1, axis=1), axis=1)
    others = g.columns(obs, 1, 1 << 30, axis=1)

    def column(k: int) -> str:
        """Column ``k`` of every car, ``(B, 1, K)``: a row to match against the slots."""
        return g.op("Transpose", g.columns(others, k, k + 1, axis=2), perm=[0, 2, 1])

    dx, dy, dvx = column(1), column(2), column(3)
    band = g.op("Round", g.op("Div", dy, g.const(LANE_WIDTH_M, d)))
    if shift is not None:
        band = g.op("Sub", band, shift)
    match = g.op("And", g.op("Greater", column(0), g.const(0.5, d)),
                 g.op("Equal", band, g.const(slot_bands(layout)[None, :, None], d)))  # fmt: skip
    ahead = slot_ahead(layout)
    side = g.op("Equal", g.op("Greater", dx, g.const(0.0, d)), g.const(ahead[None, :, None], bool))
    inf = g.const(np.inf, d)
    distance = g.where(g.op("And", match, side), g.op("Abs", dx), inf)
    nearest = g.op("ArgMin", distance, axis=2, keepdims=1, select_last_index=0)
    centre = g.op("GatherElements", distance, nearest, axis=2)
    shape = g.op("Shape", distance)

    def nearest_of(values: str) -> str:
        return g.op("GatherElements", g.op("Expand", values, shape), nearest, axis=2)

    found = g.op("Less", centre, inf)
    # closing speed = sign * (other's dvx): a car ahead closes in when slower, one behind when faster
    closing = g.op("Mul", nearest_of(dvx), g.const(np.where(ahead, -1.0, 1.0)[None, :, None], d))
    slots = _slot_features(g, found, g.where(found, centre, g.const(0.0, d)), closing)
    if not layout.lateral:
        return ego, slots
    approach = g.op("Mul", g.op("Neg", g.op("Sign", nearest_of(dy))), nearest_of(column(4)))
    return ego, g.op("Concat", slots, g.where(found, approach, g.const(0.0, d)), axis=2)


def track_nodes(g: Graph, observation: str, previous: str, cars: int) -> str:
    """:func:`~drive_il.learning.features.track` over two ``(B, 1+K, 5)`` float32 frames, ``K = cars``:
    a ``(B, 1 + 2K, 5)`` float32 object list, computed in float64 as numpy computes it.

    Over two frames every detection ends as a row with its own measurement (continuing a track or starting
    one), so the rows are the ego's, this frame's K as they are, then the previous frame's cars that no
    detection continued, coasted. numpy orders the same rows by track, which only a tie in ``|dx|`` between
    two cars of one slot could tell apart. The greedy association is K passes of one ``ArgMin`` over the
    ``(B, K * K)`` gated costs, each clearing its pair's track and detection.
    """
    d, i64 = np.float64, np.int64
    now, then = (
        g.op("Cast", observation, to=TensorProto.DOUBLE),
        g.op("Cast", previous, to=TensorProto.DOUBLE),
    )
    both_nan = g.op("And", g.op("IsNaN", now), g.op("IsNaN", then))
    differs = g.op("And", g.op("Not", g.op("Equal", now, then)), g.op("Not", both_nan))
    moved = g.op("ReduceMax", g.op("Cast", differs, to=TensorProto.INT64), axes=[1, 2], keepdims=1)
    dt = g.op("Mul", g.op("Cast", moved, to=TensorProto.DOUBLE), g.const(TRACK_PERIOD_S, d))  # (B, 1, 1)

    def ego(frame: str, k: int) -> str:
        return g.columns(g.columns(frame, 0, 1, axis=1), k, k + 1, axis=2)  # (B, 1, 1)

    def lateral_of(frame: str) -> tuple[str, str, str]:
        """features._ego_lateral: position across the road, lateral speed, lane count."""
        y = g.op("Add", g.op("Mul", g.const(LANE_WIDTH_M, d), ego(frame, 0)), ego(frame, 2))
        return y, g.op("Mul", ego(frame, 1), ego(frame, 3)), g.op("Add", ego(frame, 0), ego(frame, 4))

    (y_then, vy_then, lanes_then), (y_now, vy_now, lanes_now) = lateral_of(then), lateral_of(now)
    changed = g.op(
        "And", g.op("Equal", lanes_now, lanes_then), g.op("Not", g.op("Equal", ego(now, 0), ego(then, 0)))
    )
    integrated = g.op("Mul", dt, g.op("Mul", g.const(0.5, d), g.op("Add", vy_then, vy_now)))
    lateral = g.where(changed, g.op("Sub", integrated, g.op("Sub", y_now, y_then)), g.const(0.0, d))
    tracks, detections = g.columns(then, 1, 1 << 30, axis=1), g.columns(now, 1, 1 << 30, axis=1)

    def track_column(k: int) -> str:
        return g.columns(tracks, k, k + 1, axis=2)  # (B, K, 1): a track per row

    def detection_column(k: int) -> str:
        return g.op("Transpose", g.columns(detections, k, k + 1, axis=2), perm=[0, 2, 1])  # (B, 1, K)

    alive = g.op("Greater", track_column(0), g.const(0.5, d))
    x, y, vx, vy = (track_column(k) for k in range(1, 5))
    half = g.const(0.5, d)
    mean_vx = g.op("Mul", half, g.op("Add", vx, detection_column(3)))
    mean_vy = g.op("Mul", half, g.op("Add", vy, detection_column(4)))
    ex = g.op(
        "Div",
        g.op("Sub", g.op("Add", x, g.op("Mul", dt, mean_vx)), detection_column(1)),
        g.const(GATE_DX_M, d),
    )
    predicted_y = g.op("Add", g.op("Add", y, g.op("Mul", dt, mean_vy)), lateral)
    ey = g.op("Div", g.op("Sub", predicted_y, detection_column(2)), g.const(GATE_DY_M, d))
    cost = g.op("Add", g.op("Mul", ex, ex), g.op("Mul", ey, ey))
    inf = g.const(np.inf, d)
    gated = g.op("And", g.op("And", alive, g.op("Greater", detection_column(0), half)),
                 g.op("LessOrEqual", cost, g.const(1.0, d)))  # fmt: skip
    flat = g.op("Reshape", g.where(gated, cost, inf), g.const([0, cars * cars], i64))
    index = g.const(np.arange(cars)[None, :], i64)
    matched = g.const(np.zeros((1, cars), bool), bool)
    for _ in range(cars):
        pair = g.op("ArgMin", flat, axis=1, keepdims=1, select_last_index=0)  # (B, 1)
        hit = g.op("Less", g.op("GatherElements", flat, pair, axis=1), inf)
        row = g.op(
            "And", g.op("Equal", index, g.op("Div", pair, g.const(cars, i64))), hit
        )  # (B, K) the track
        col = g.op("And", g.op("Equal", index, g.op("Mod", pair, g.const(cars, i64))), hit)  # the detection
        matched = g.op("Or", matched, row)
        taken = g.op(
            "Or", g.op("Unsqueeze", row, g.const([2], i64)), g.op("Unsqueeze", col, g.const([1], i64))
        )
        flat = g.where(g.op("Reshape", taken, g.const([0, cars * cars], i64)), inf, flat)
    coasting = g.op("And", alive, g.op("Unsqueeze", g.op("Not", matched), g.const([2], i64)))  # (B, K, 1)
    zero = g.const(0.0, d)
    speed_change = g.where(g.op("Greater", dt, zero), g.op("Sub", ego(now, 1), ego(then, 1)), zero)
    coast_vx = g.op("Sub", vx, speed_change)  # the other car keeps its speed, the ego's changed
    coast_x = g.op("Add", x, g.op("Mul", dt, g.op("Mul", half, g.op("Add", vx, coast_vx))))
    coast_y = g.op(
        "Add", g.op("Add", y, g.op("Mul", dt, vy)), lateral
    )  # numpy's mean of vy and vy: vy exactly
    coasted = g.op("Concat", g.op("Cast", coasting, to=TensorProto.DOUBLE), g.where(coasting, coast_x, zero),
                   g.where(coasting, coast_y, zero), g.where(coasting, coast_vx, zero),
                   g.where(coasting, vy, zero), axis=2)  # fmt: skip
    rows_out = g.op("Concat", g.columns(now, 0, 1, axis=1), detections, coasted, axis=1)
    return g.op("Cast", rows_out, to=TensorProto.FLOAT)


def hold_nodes(g: Graph, current: str, previous: str) -> str:
    """:func:`~drive_il.learning.features.hold` over one earlier frame on ``(B, S, per_slot)`` slots: a slot
    whose car was closer then keeps that reading."""
    closer = g.op("Less", g.columns(previous, 0, 1, axis=2), g.columns(current, 0, 1, axis=2))
    return g.where(closer, previous, current)


def rows(g: Graph, x: str, start: str, stop: str) -> str:
    """``x[start:stop]`` along the batch axis, with ``start`` / ``stop`` computed ``(1,)`` int64 tensors."""
    return g.op("Slice", x, start, stop, g.const([0], np.int64))


def features_nodes(
    g: Graph, observation: str, earlier: Sequence[str], layout: SlotLayout, *, cars: int
) -> str:
    """The lane-slot feature vector ``(B, layout.inputs)`` float32; held over the ``earlier`` frames (most
    recent first) when given.

    All frames go through the slot nodes as one ``(F B, ...)`` batch (one set of nodes, which is what a
    single decision costs onnxruntime); a slot keeps the closest reading, ties the more recent. With
    ``layout.aligned`` each earlier frame's bands are shifted by the ego's lane change since. With
    ``layout.tracked`` (one earlier frame) the slots read :func:`track_nodes` instead; ``cars``: the K rows
    of other vehicles the sensor's array holds.
    """
    if layout.tracked:
        if len(earlier) != 1:
            raise ValueError(f"the ONNX tracker follows tracks over two frames, not {len(earlier) + 1}")
        ego, slots = lane_slot_nodes(g, track_nodes(g, observation, earlier[0], cars), layout)
    elif not earlier:
        ego, slots = lane_slot_nodes(g, observation, layout)
    else:
        batch = g.columns(g.op("Shape", observation), 0, 1, axis=0)
        shift = None
        if layout.aligned:

            def ego_column(frame: str, k: int) -> str:
                """Column ``k`` of the ego row, ``(B, 1, 1)`` float64."""
                ego_row = g.columns(g.columns(frame, 0, 1, axis=1), k, k + 1, axis=2)
                return g.op("Cast", ego_row, to=TensorProto.DOUBLE)

            def lane_shift(frame: str) -> str:
                """``features.lane_shift``: the change in lanes_left while lanes_left + lanes_right is unchanged."""
                then = ego_column(frame, 0)
                same_road = g.op(
                    "Equal", g.op("Add", now, now_right), g.op("Add", then, ego_column(frame, 4))
                )
                return g.where(same_road, g.op("Sub", now, then), g.const(0.0, np.float64))

            now, now_right = ego_column(observation, 0), ego_column(observation, 4)
            shifts = [g.op("Sub", now, now)] + [lane_shift(f) for f in earlier]
            shift = g.op("Concat", *shifts, axis=0)
        ego_all, slots_all = lane_slot_nodes(g, g.op("Concat", observation, *earlier, axis=0), layout, shift)
        bounds = [g.const([0], np.int64), batch]
        for _ in earlier:
            bounds.append(g.op("Add", bounds[-1], batch))
        ego = rows(g, ego_all, bounds[0], bounds[1])
        slots = rows(g, slots_all, bounds[0], bounds[1])
        for k in range(1, len(bounds) - 1):
            slots = hold_nodes(g, slots, rows(g, slots_all, bounds[k], bounds[k + 1]))
    flat = g.op("Reshape", slots, g.const([0, layout.slots * layout.per_slot], np.int64))
    return g.op("Cast", g.op("Concat", ego, flat, axis=1), to=TensorProto.FLOAT)


def mlp_nodes(g: Graph, x: str, layers: list[tuple[np.ndarray, np.ndarray]], out: str | None) -> str:
    """tanh MLP over float32 ``x``: ``x @ W + b`` per layer, tanh between layers; the last layer's output ``out``."""
    for k, (w, b) in enumerate(layers):
        last = k == len(layers) - 1
        y = g.op(
            "Add",
            g.op("MatMul", x, g.const(w, np.float32)),
            g.const(b, np.float32),
            out=out if last else None,
        )
        x = y if last else g.op("Tanh", y)
    return x


def ensemble_nodes(
    g: Graph,
    x: str,
    networks: list[list[tuple[np.ndarray, np.ndarray]]],
    actions: int,
    out: str,
    *,
    risk_max: bool = False,
) -> str:
    """``combine_members`` of the networks' heads over ``x``, in float64, then float32 ``out``: the log of
    the mean softmax, and the logit of the mean collision probability (``log sum p - log sum (1 - p)``), or
    with ``risk_max`` the members' highest collision logit."""
    heads = [g.op("Cast", mlp_nodes(g, x, layers, None), to=TensorProto.DOUBLE) for layers in networks]
    probabilities = g.op(
        "Sum", *(g.op("Exp", g.op("LogSoftmax", g.columns(h, 0, actions, axis=1), axis=1)) for h in heads)
    )
    parts = [g.op("Sub", g.op("Log", probabilities), g.const(np.log(len(networks)), np.float64))]
    if networks[0][-1][1].shape[0] == 2 * actions:
        risks = [g.columns(h, actions, 2 * actions, axis=1) for h in heads]
        if risk_max:
            parts.append(g.op("Max", *risks))
        else:
            collide = g.op("Sum", *(g.op("Sigmoid", r) for r in risks))
            clear = g.op("Sum", *(g.op("Sigmoid", g.op("Neg", r)) for r in risks))
            parts.append(g.op("Sub", g.op("Log", collide), g.op("Log", clear)))
    combined = parts[0] if len(parts) == 1 else g.op("Concat", *parts, axis=1)
    return g.op("Cast", combined, to=TensorProto.FLOAT, out=out)


def veto_nodes(g: Graph, outputs: str, actions: int, limit: float | np.ndarray | None, out: str) -> str:
    """``(B,)`` int64 meta-action indices from ``(B, actions[*2])`` head outputs (``kernels.meta_choice``);
    ``limit``: one collision-logit limit, or ``(actions,)`` of them, one per meta-action."""
    logits = g.columns(outputs, 0, actions, axis=1)
    if limit is None:
        return g.op("ArgMax", logits, axis=1, keepdims=0, select_last_index=0, out=out)
    risk = g.columns(outputs, actions, 2 * actions, axis=1)
    allowed = g.op("LessOrEqual", g.op("Cast", risk, to=TensorProto.DOUBLE), g.const(limit, np.float64))
    masked = g.where(allowed, logits, g.const(-np.inf, np.float32))
    best = g.op("ArgMax", masked, axis=1, keepdims=0, select_last_index=0)
    least_risky = g.op("ArgMin", risk, axis=1, keepdims=0, select_last_index=0)
    any_allowed = g.op("Cast", g.op("ReduceMax", g.op("Cast", allowed, to=TensorProto.INT64), axes=[1], keepdims=0),
                       to=TensorProto.BOOL)  # fmt: skip
    return g.op("Where", any_allowed, best, least_risky, out=out)


def continuous_nodes(g: Graph, outputs: str, lows: np.ndarray, highs: np.ndarray, out: str) -> str:
    """``(B, 2)`` float64 (acceleration [m/s^2], steering [rad]): ``unit_to_action(tanh(mean))``, float32 then float64."""
    f = np.float32
    unit = g.op("Clip", g.op("Tanh", g.columns(outputs, 0, 2, axis=1)), g.const(-1.0, f), g.const(1.0, f))
    half = g.op(
        "Cast", g.op("Mul", g.op("Add", unit, g.const(1.0, f)), g.const(0.5, f)), to=TensorProto.DOUBLE
    )
    return g.op(
        "Add", g.const(lows, np.float64), g.op("Mul", half, g.const(highs - lows, np.float64)), out=out
    )
