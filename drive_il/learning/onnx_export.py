"""A saved student as one ONNX file, and that file driving as a drive-il policy through onnxruntime.

``drive-il export onnx STUDENT --out FILE`` writes :func:`student_model`: the whole decision from the
sensor's array to the action (features, normalisation, MLP, safety veto; see
:mod:`drive_il.learning.onnx_graph`), so a car's computer needs only an ONNX runtime. The file's
interface, batch size free:

- input ``observation``: float32 ``(B, *spec.shape)``, the sensor's array;
- input ``previous_observation`` (students with held or tracked lane slots only): the same sensor's array one
  decision earlier; at an episode's first decision, the observation itself (what the student does
  after a reset); with slots held over two frames also ``previous_observation_2``, two decisions
  earlier (the episode's first observation while there is none);
- output ``action``: int64 ``(B,)`` meta-action indices (``LANE_LEFT, IDLE, LANE_RIGHT, FASTER,
  SLOWER``), veto applied; or float64 ``(B, 2)`` (acceleration [m/s^2], steering [rad]);
- output ``outputs``: float32 ``(B, H)``, the network's head: 5 logits, then 5 collision logits with a
  safety head; or the Gaussian head's 2 means and 2 log-stds (pre-tanh).

The model's metadata carries the student's card fields a user needs: the sensor spec (and its
fingerprint), the feature map, the safety threshold, the action config.

onnx and onnxruntime are imported only when called (the ``ecosystem`` extra); without them the
command is one line and exit code 2.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from drive_il.config_student import EnsembleVeto
from drive_il.errors import PolicyError
from drive_il.learning import kernels
from drive_il.learning.features import LAYOUTS, FeatureMap
from drive_il.learning.students import META_ACTIONS, N_META_ACTIONS, Student
from drive_il.policies.base import Observes, Policy
from drive_il.rollout.decision import Decision, Driver
from drive_il.sim.actions import Action, ActionSpace, ContinuousAction

OBSERVATION, PREVIOUS, ACTION, OUTPUTS = "observation", "previous_observation", "action", "outputs"
MISSING = "ONNX export needs onnx and onnxruntime (pip install -e '.[ecosystem]')"


def require_onnx() -> None:
    """Refuse in one line where the ``ecosystem`` extra is not installed."""
    try:
        import onnx  # noqa: F401
        import onnxruntime  # noqa: F401
    except ImportError:
        raise PolicyError(MISSING) from None


def history_inputs(student: Student) -> list[str]:
    """The inputs for the earlier observations the student's feature map holds over, most recent first."""
    layout = LAYOUTS.get(student.feature_map)
    frames = layout.memory if layout is not None else 0
    return [PREVIOUS if m == 1 else f"{PREVIOUS}_{m}" for m in range(1, frames + 1)]


def student_model(student: Student):
    """The student's decision as an ``onnx.ModelProto`` (checked by ``onnx.checker``)."""
    require_onnx()
    import onnx
    from onnx import TensorProto, helper

    from drive_il.learning import onnx_graph as og

    g = og.Graph()
    shape = ["batch", *student.spec.shape]
    inputs = [helper.make_tensor_value_info(OBSERVATION, TensorProto.FLOAT, shape)]
    if student.feature_map is FeatureMap.RAW:
        x = g.op("Flatten", OBSERVATION, axis=1)
    else:
        earlier = history_inputs(student)
        inputs += [helper.make_tensor_value_info(name, TensorProto.FLOAT, shape) for name in earlier]
        x = og.features_nodes(
            g, OBSERVATION, earlier, LAYOUTS[student.feature_map], cars=student.spec.shape[0] - 1
        )
    networks = student.folded_networks  # what the student drives with, so both compute the same
    if len(networks) == 1:
        og.mlp_nodes(g, x, networks[0], OUTPUTS)
    else:
        og.ensemble_nodes(g, x, networks, N_META_ACTIONS, OUTPUTS,
                          risk_max=student.ensemble_veto is EnsembleVeto.MAX)  # fmt: skip
    head = networks[0][-1][1].shape[0]
    if student.action.space is ActionSpace.DISCRETE_META:
        thresholds = student.veto_thresholds
        limits = None if thresholds is None else np.array([kernels.risk_limit(t) for t in thresholds])
        og.veto_nodes(g, OUTPUTS, N_META_ACTIONS, limits, ACTION)
        action_info = helper.make_tensor_value_info(ACTION, TensorProto.INT64, ["batch"])
    else:
        lows, highs = (np.asarray(b) for b in student.action.bounds)
        og.continuous_nodes(g, OUTPUTS, lows, highs, ACTION)
        action_info = helper.make_tensor_value_info(ACTION, TensorProto.DOUBLE, ["batch", 2])
    outputs = [action_info, helper.make_tensor_value_info(OUTPUTS, TensorProto.FLOAT, ["batch", head])]
    graph = helper.make_graph(g.nodes, f"drive_il_{student.name}", inputs, outputs, g.initializers)
    model = helper.make_model(
        graph, opset_imports=[helper.make_opsetid("", og.OPSET)], producer_name="drive-il"
    )
    model.ir_version = 8  # what opset 17 needs; readable by onnxruntime 1.14 and later
    helper.set_model_props(model, {
        "name": student.name,
        "features": student.feature_map.value,
        "safety_threshold": json.dumps(student.safety_threshold),
        "ensemble_veto": student.ensemble_veto.value,
        "lane_change_threshold": json.dumps(student.lane_change_threshold),
        "sensor_spec": student.spec.canonical_json(),
        "sensor_spec_fingerprint": student.spec.fingerprint(),
        "action": json.dumps(student.action.model_dump(mode="json"), sort_keys=True),
    })  # fmt: skip
    onnx.checker.check_model(model, full_check=True)
    return model


def write_onnx(student: Student, out: Path) -> Path:
    """Write ``student`` to the ONNX file ``out`` (atomically)."""
    from drive_il.jobs import files

    files.write_bytes(out, student_model(student).SerializeToString())
    return out


def export_onnx(student_folder: Path, out: Path) -> Path:
    """Write the student saved in ``student_folder`` to the ONNX file ``out``."""
    return write_onnx(Student.load(student_folder), out)


class OnnxStudent(Policy):
    """An exported student driving through onnxruntime, one decision per call (batch 1, one thread).

    It keeps the last observations for ``previous_observation`` (and ``_2``), as the student keeps its memory.
    """

    observes = Observes.SENSOR

    def __init__(self, path: Path, student: Student, *, name: str = "onnx") -> None:
        require_onnx()
        import onnxruntime

        options = onnxruntime.SessionOptions()
        options.intra_op_num_threads = options.inter_op_num_threads = 1
        options.add_session_config_entry(
            "session.intra_op.allow_spinning", "0"
        )  # batch 1: nothing to wait for
        self.session = onnxruntime.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
        self.name = name
        self.action = student.action
        self._meta = student.action.space is ActionSpace.DISCRETE_META
        self._history_inputs = history_inputs(student)
        self._earlier: list[np.ndarray] = []

    def reset(self, *, seed: int) -> None:
        self._earlier = []

    def run(
        self, observations: np.ndarray, history: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(action, outputs)`` for a batch. ``history``: ``(B, H, *shape)`` earlier observations, most recent
        first, or ``(B, *shape)`` the one before (see the module docstring); default the batch itself."""
        feeds = {OBSERVATION: observations}
        if history is not None and history.ndim == observations.ndim:
            history = history[:, None]
        if history is not None and history.shape[1] < len(self._history_inputs):
            raise ValueError(f"this student holds {len(self._history_inputs)} earlier frames, "
                             f"the history gives {history.shape[1]}")  # fmt: skip
        for m, name in enumerate(self._history_inputs):
            feeds[name] = observations if history is None else history[:, m]
        action, outputs = self.session.run([ACTION, OUTPUTS], feeds)
        return action, outputs

    def choose(self, observation: np.ndarray) -> Decision:
        batch = observation[None].astype(np.float32, copy=False)
        frames = len(self._history_inputs)
        history = None
        if frames:
            earlier = self._earlier or [batch]  # before the episode's first frame: the first frame
            history = np.stack(earlier + earlier[-1:] * (frames - len(earlier)), axis=1)
        action, _ = self.run(batch, history)
        self._earlier = [batch, *self._earlier][:frames]
        return Decision(action=self._to_action(action[0]), driver=Driver.STUDENT)

    def _to_action(self, value: np.ndarray) -> Action:
        if self._meta:
            return META_ACTIONS[int(value)]
        return ContinuousAction(float(value[0]), float(value[1]))  # the graph scaled to physical units
