"""The C kernel a student drives with, on synthetic networks and arrays."""

from __future__ import annotations

import copy
import itertools
import pickle

import numpy as np
import pytest

from drive_il.learning.features import FeatureMap, featurize
from drive_il.learning.kernels import SLOT_INPUTS, make_kernel, pack_layers, risk_limit

CHOICES = ("idle", "left", "right", "faster", "slower")


def identity(n: int) -> list[tuple[np.ndarray, np.ndarray]]:
    return [(np.eye(n, dtype=np.float32), np.zeros(n, np.float32))]


def random_layers(rng, widths: list[int]) -> list[tuple[np.ndarray, np.ndarray]]:
    return [
        (rng.standard_normal((a, b)).astype(np.float32) * 0.3, rng.standard_normal(b).astype(np.float32))
        for a, b in itertools.pairwise(widths)
    ]


def numpy_mlp(layers, x: np.ndarray) -> np.ndarray:
    for k, (w, b) in enumerate(layers):
        x = x @ w + b
        if k < len(layers) - 1:
            x = np.tanh(x)
    return x


def test_the_mlp_matches_numpy_on_raw_inputs():
    rng = np.random.default_rng(0)
    layers = random_layers(rng, [12, 16, 8, 4])
    kernel = make_kernel([layers], features=FeatureMap.RAW)
    for _ in range(20):
        x = rng.standard_normal(12).astype(np.float32)
        out = np.empty(4, np.float32)
        kernel.outputs(x.reshape(3, 4), out)
        np.testing.assert_allclose(out, numpy_mlp(layers, x), rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize(
    ("outputs", "threshold", "expected"),
    [
        ([0, 3, 1, 3, 2], None, 1),  # the best logit; the first of equal ones
        ([0, 3, 1, 2, 2, 0, 1, -1, -1, -1], 0.5, 3),  # "left" is vetoed (collision logit 1 > 0)
        ([0, 3, 1, 2, 2, 2, 1, 5, 3, 0.5], 0.5, 4),  # all vetoed: the least risky
    ],
)
def test_the_veto_takes_the_best_allowed_action(outputs, threshold, expected):
    n = len(outputs)
    kernel = make_kernel([identity(n)], features=FeatureMap.RAW, choices=CHOICES, safety_threshold=threshold)
    observation = np.asarray(outputs, np.float32)
    assert kernel.choose(observation) == CHOICES[expected]
    assert kernel.meta_action(observation) == expected


def test_reset_and_copies_forget_the_held_frame():
    seen = np.zeros((6, 5), np.float32)
    seen[0] = [1, 22.0, 0.1, 0.0, 1]
    seen[1] = [1, -2.0, 4.0, -5.7, 0.0]  # a car alongside, one lane left
    missed = seen.copy()
    missed[1] = 0.0

    def slots(kernel, frame):
        out = np.empty(SLOT_INPUTS, np.float32)
        kernel.outputs(frame, out)
        return out

    kernel = make_kernel([identity(SLOT_INPUTS)], features=FeatureMap.HELD_LANE_SLOTS)
    slots(kernel, seen)
    held = slots(kernel, missed)
    fresh = featurize(missed[None], FeatureMap.LANE_SLOTS)[0]
    assert not np.allclose(held, fresh), "the missed car is held for one frame"
    slots(kernel, seen)
    for twin in (copy.deepcopy(kernel), pickle.loads(pickle.dumps(kernel))):
        np.testing.assert_array_equal(slots(twin, missed), fresh)
    kernel.reset()
    np.testing.assert_array_equal(slots(kernel, missed), fresh)


def test_a_copy_decides_like_the_original():
    rng = np.random.default_rng(1)
    kernel = make_kernel([random_layers(rng, [SLOT_INPUTS, 8, 10])], features=FeatureMap.LANE_SLOTS, choices=CHOICES,
        safety_threshold=0.2,
    )  # fmt: skip
    twin = pickle.loads(pickle.dumps(kernel))
    for _ in range(30):
        frame = np.zeros((6, 5), np.float32)
        frame[0] = [1, 25.0, 0.1, 0.0, 1]
        frame[1:4] = np.column_stack([np.ones(3), rng.uniform(-50, 50, (3, 3)), np.zeros(3)])
        assert twin.choose(frame) == kernel.choose(frame)


def test_bad_inputs_are_refused_with_a_reason():
    rng = np.random.default_rng(2)
    layers = random_layers(rng, [10, 4, 5])
    kernel = make_kernel([layers], features=FeatureMap.RAW, choices=CHOICES)
    with pytest.raises(ValueError, match="float32"):
        kernel.choose(np.zeros(10))
    with pytest.raises(ValueError, match="sensor shape"):
        kernel.choose(np.zeros(11, np.float32))
    with pytest.raises(ValueError, match="sensor shape"):
        make_kernel([identity(SLOT_INPUTS)], features=FeatureMap.LANE_SLOTS).outputs(
            np.zeros(7, np.float32), np.empty(SLOT_INPUTS, np.float32)
        )
    with pytest.raises(ValueError, match="out must be"):
        kernel.outputs(np.zeros(10, np.float32), np.empty(4, np.float32))
    with pytest.raises(TypeError, match="meta-action"):
        make_kernel([layers], features=FeatureMap.RAW).choose(np.zeros(10, np.float32))
    with pytest.raises(ValueError, match="lane slots' width"):
        make_kernel([layers], features=FeatureMap.LANE_SLOTS)
    with pytest.raises(ValueError, match="one or two values per action"):
        make_kernel([random_layers(rng, [10, 4, 7])], features=FeatureMap.RAW, choices=CHOICES)
    flat, dims = pack_layers(layers)
    with pytest.raises(ValueError, match="flat does not hold"):
        type(kernel)(flat[:-1].tobytes(), dims.tobytes(), 0, False, False, 0, 0.0, None)


def edge_risk(threshold: float) -> np.float32:
    """The smallest float32 collision logit above the limit in float64: vetoed, though a float32 comparison
    with the limit rounded to float32 may let it through."""
    limit = risk_limit(threshold)
    edge = np.float32(limit)
    return edge if float(edge) > limit else np.nextafter(edge, np.float32(np.inf))


def test_the_veto_compares_risk_in_float64():
    outputs = np.array(
        [0, 5, 1, 0, 0, -10, edge_risk(0.05), -10, -10, -10], np.float32
    )  # IDLE best, its risk on the edge
    kernel = make_kernel([identity(10)], features=FeatureMap.RAW, choices=CHOICES, safety_threshold=0.05)
    assert kernel.meta_action(outputs) == 2, "IDLE is vetoed: its risk is above the limit in float64"


def test_the_kernel_takes_up_to_65_rows_and_refuses_more():
    kernel = make_kernel([identity(SLOT_INPUTS)], features=FeatureMap.HELD_LANE_SLOTS)
    out = np.empty(SLOT_INPUTS, np.float32)
    frame = np.zeros((65, 5), np.float32)
    frame[0] = [1, 22.0, 0.0, 0.0, 1]
    frame[64] = [1, -2.0, 4.0, -5.7, 0.0]  # the 64th car: the last row the kernel remembers
    kernel.outputs(frame, out)
    np.testing.assert_allclose(out, featurize(frame[None], FeatureMap.HELD_LANE_SLOTS)[0], rtol=1e-6)
    with pytest.raises(ValueError, match="not 1 to 65 rows of 5"):
        kernel.outputs(np.zeros((66, 5), np.float32), out)
