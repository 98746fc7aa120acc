"""Property: a student folder whose card or weights were mutated (keys dropped, replaced or retyped, tensors
reshaped, recast, emptied) either loads and drives, or is refused with one PolicyError line, never a traceback."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from safetensors.numpy import load as load_tensors
from safetensors.numpy import save

from drive_il.errors import DriveILError
from drive_il.learning.students import StudentFiles
from drive_il.sensors import make_sensor

from .conftest import random_student, tiny_highway


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    scenario = tiny_highway(duration_s=4)
    folder = random_student(scenario, tmp_path_factory.mktemp("student") / "s")
    files = StudentFiles.read(folder)
    return scenario, files, json.loads(files.card), load_tensors(files.weights)


TENSOR_CHANGES = ("drop", "float64", "int64", "float16", "transpose", "shrink", "nan", "empty")


def change_tensor(tensor: np.ndarray, how: str) -> np.ndarray | None:
    with np.errstate(invalid="ignore"):  # NaN cast to int64: the point is a tensor of the wrong kind
        return _changed(tensor, how)


def _changed(tensor: np.ndarray, how: str) -> np.ndarray | None:
    return {
        "drop": None,
        "float64": tensor.astype(np.float64),
        "int64": tensor.astype(np.int64),
        "float16": tensor.astype(np.float16),
        "transpose": np.ascontiguousarray(tensor.T),
        "shrink": tensor[..., :-1] if tensor.shape[-1] > 1 else tensor[..., :0],
        "nan": np.full_like(tensor, np.nan),
        "empty": np.zeros((0,), tensor.dtype),
    }[how]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_a_mutated_student_folder_loads_or_is_refused_in_one_line(saved, mutations, data):
    scenario, files, card, tensors = saved
    card, tensors = json.loads(json.dumps(card)), dict(tensors)
    mutations.apply(card, data, at_most=2)
    for _ in range(data.draw(st.integers(min_value=0, max_value=2))):
        name = data.draw(st.sampled_from(sorted(tensors)))
        changed = change_tensor(tensors.pop(name), data.draw(st.sampled_from(TENSOR_CHANGES)))
        if changed is not None:
            tensors[name] = changed
    mutated = StudentFiles(folder=files.folder, card=json.dumps(card).encode(), weights=save(tensors))
    try:
        student = mutated.load(scenario=scenario)
    except DriveILError as exc:
        assert len(str(exc).splitlines()) == 1 and str(exc).startswith(files.folder), str(exc)
        return
    observation = np.zeros(make_sensor(scenario.sensor).spec.shape, np.float32)
    student.act(observation)  # a student that loads drives
