"""MCAP logs on disk: written by real roll-outs, read back generically, damaged, recovered, replayed."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from drive_il.experts.expert import Expert
from drive_il.jobs.files import partial_path
from drive_il.policies.autopilot import Autopilot
from drive_il.recording import writer as writer_module
from drive_il.recording.dataset import load_dataset
from drive_il.recording.reader import LogError, episodes, info, iter_messages, recover, scan
from drive_il.recording.replay import replay
from drive_il.recording.writer import LogWriter, Topic
from drive_il.rollout.episode import Recording, run_episode
from drive_il.scenarios import load_scenario
from drive_il.sensors import make_sensor
from drive_il.sim.factory import make_backend

ROOT = Path(__file__).resolve().parents[2]


def write_log(
    path: Path, seeds, *, policy: str = "expert", scenario_name: str = "highway", sensor=None
) -> Path:
    scenario = load_scenario(scenario_name)
    if sensor is not None:
        scenario = scenario.model_copy(update={"sensor": sensor})
    expert = Expert.for_scenario(scenario)
    driver = expert if policy == "expert" else Autopilot()
    with (
        make_backend(scenario) as backend,
        LogWriter(
            path,
            scenario=scenario,
            sensor_spec=make_sensor(scenario.sensor).spec,
            backend_version=backend.version,
        ) as log,
    ):
        for seed in seeds:
            run_episode(backend, scenario, driver, seed, recording=Recording(log=log, labeler=expert))
    return path


@pytest.fixture(scope="module")
def log3(tmp_path_factory) -> Path:
    return write_log(tmp_path_factory.mktemp("logs") / "three.mcap", [1, 2, 3])


def test_info_counts_episodes_steps_and_topics(log3: Path):
    report = info(log3)
    assert report["episodes"] == 3 and report["complete"]
    assert report["policies"] == {"expert": 3}
    steps = report["steps"]
    for topic in (
        Topic.OBSERVATION,
        Topic.EXPERT_LABEL,
        Topic.EXECUTED_ACTION,
        Topic.CONTROL,
        Topic.EXPERT_PLAN,
    ):
        assert report["topics"][topic] == steps
    assert report["topics"][Topic.WORLD] == steps + 3, "one terminal world per episode"
    assert report["topics"][Topic.SCENE] == steps + 3
    assert report["compression_ratio"] > 1.5


def test_every_message_decodes_with_a_generic_reader_and_only_the_embedded_schemas(log3: Path):
    script = textwrap.dedent(
        f"""
        import sys
        from mcap.reader import make_reader
        from mcap_protobuf.decoder import DecoderFactory
        counts = {{}}
        with open({str(log3)!r}, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for schema, channel, message, decoded in reader.iter_decoded_messages():
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                if channel.topic == "/drive_il/world":
                    assert len(decoded.x_m) == len(decoded.speed_mps) > 1
        assert "drive_il" not in sys.modules, "decoded without drive_il"
        print(sum(counts.values()), len(counts))
        """
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd="/", timeout=120)
    assert out.returncode == 0, out.stderr
    total, topics = map(int, out.stdout.split())
    assert topics == 13 and total == sum(info(log3)["topics"].values())  # /foxglove/ego included


def test_replay_verify_reproduces_every_step(log3: Path, tmp_path: Path):
    result = replay(log3, episode=1, verify=True, video=tmp_path / "e1.gif")
    assert result.divergence is None and result.steps > 5
    import imageio.v3 as iio

    frames = iio.imread(tmp_path / "e1.gif", index=None)
    assert frames.shape[0] == result.steps + 1 and frames.mean() > 10, "real frames, not blank"


def test_a_fast_engine_log_replays_identically_on_stock_highway_env(log3: Path):
    from drive_il.config import Engine
    from drive_il.recording.replay import scenario_of

    assert scenario_of(log3).road.engine is Engine.FAST, "logs record the engine they were driven on"
    for episode in range(3):
        assert replay(log3, episode=episode, verify=True, engine=Engine.STOCK).divergence is None


def test_replay_verify_detects_a_divergence(tmp_path: Path):
    """A log of a different world (other traffic density) cannot be replayed in this one."""
    path = write_log(tmp_path / "a.mcap", [5])
    import drive_il.recording.replay as replay_module

    original = replay_module.scenario_of

    def denser(p):
        s = original(p)
        return s.model_copy(update={"road": s.road.model_copy(update={"density": 1.5})})

    replay_module.scenario_of = denser
    try:
        result = replay(path, episode=0, verify=True)
    finally:
        replay_module.scenario_of = original
    assert result.divergence is not None
    step, field = result.divergence
    assert step == 0 and field.startswith("vehicles.")


def test_dataset_loads_labels_and_splits_by_episode(log3: Path):
    data = load_dataset([log3])
    assert len(data) == info(log3)["steps"]
    assert data.observations.dtype == np.float32 and data.observations.shape[1:] == data.spec.shape
    assert (data.label_meta >= 0).all() and (data.label_meta == data.executed_meta).all(), "the expert drove"
    assert data.expert_drove.all()
    assert np.isin(data.label_collides, [0, 1]).all(), "the expert judged every action of every state"
    assert not data.label_collides[np.arange(len(data)), data.label_meta].any(), (
        "its own choice never collides"
    )
    first = data.step == 0
    np.testing.assert_array_equal(data.previous_observations[first], data.observations[first])
    later = ~first[1:]  # row i + 1 continues the episode of row i
    np.testing.assert_array_equal(data.previous_observations[1:][later], data.observations[:-1][later])
    train, val = data.split_by_episode(0.34, np.random.default_rng(0))
    assert len(train) + len(val) == len(data)
    assert not set(train.episodes) & set(val.episodes)


def test_dataset_filters(tmp_path: Path, log3: Path):
    auto = write_log(tmp_path / "auto.mcap", [7], policy="autopilot")
    both = load_dataset([log3, auto])
    only_auto = load_dataset([log3, auto], policies=["autopilot"])
    assert len(both) == len(only_auto) + len(load_dataset([log3]))
    assert not only_auto.expert_drove.any(), "the autopilot drove, the expert only labelled"
    assert (only_auto.label_meta >= 0).all()
    assert len(load_dataset([log3], expert_drove=False)) == 0
    assert len(load_dataset([log3], rounds=[1])) == 0
    with pytest.raises(LogError, match="recorded in another world"):
        load_dataset([log3], world_hash="0" * 64)
    assert len(load_dataset([log3], world_hash=load_scenario("highway").world_hash())) == len(
        load_dataset([log3])
    )


def test_dataset_refuses_mixed_sensor_specs(tmp_path: Path, log3: Path):
    from drive_il.config import KinematicsSensorConfig

    other = write_log(tmp_path / "k3.mcap", [1], sensor=KinematicsSensorConfig(vehicles=3))
    with pytest.raises(LogError, match="sensor spec differs"):
        load_dataset([log3, other])


@pytest.mark.parametrize(
    "damage, expected",
    [
        (lambda d: b"", "empty file"),
        (lambda d: b"not an mcap file at all", "not an MCAP file"),
        (lambda d: d[: len(d) // 2], "truncated"),
        (
            lambda d: (
                d[: len(d) // 3]
                + bytes(b ^ 0xFF for b in d[len(d) // 3 : len(d) // 3 + 300])
                + d[len(d) // 3 + 300 :]
            ),
            "corrupt",
        ),
    ],
    ids=["empty", "foreign", "truncated", "bit-flipped"],
)
def test_damaged_files_give_one_clear_line(tmp_path: Path, log3: Path, damage, expected):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(damage(log3.read_bytes()))
    out = subprocess.run(
        [sys.executable, "-m", "drive_il.cli.main", "logs", "info", str(bad)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 2
    assert out.stderr.strip().startswith(f"{bad}: ") and expected in out.stderr
    assert "Traceback" not in out.stderr
    if expected in ("truncated", "corrupt"):
        report = recover(bad, tmp_path / "fixed.mcap")
        assert 1 <= report.episodes_kept < 3
        assert info(tmp_path / "fixed.mcap")["episodes"] == report.episodes_kept
        assert replay(tmp_path / "fixed.mcap", episode=0, verify=True).divergence is None


def test_newer_schema_is_refused(tmp_path: Path, monkeypatch):
    monkeypatch.setattr(writer_module, "SCHEMA_VERSION", 99)
    path = write_log(tmp_path / "future.mcap", [1])
    with pytest.raises(LogError, match="schema version 99, newer than this drive-il reads"):
        load_dataset([path])


def test_a_killed_collection_loses_at_most_the_episode_in_progress(tmp_path: Path):
    out = tmp_path / "killed.mcap"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "drive_il.cli.main",
            "collect",
            "highway",
            "--policy",
            "autopilot",
            "--episodes",
            "200",
            "--out",
            str(out),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        cwd=ROOT,
    )
    partial = partial_path(out)  # where the log grows until it is complete: no command reads it as a log
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline:
            time.sleep(1.0)
            if partial.exists() and partial.stat().st_size > 0:
                found = scan(partial)
                ends = [m for m in found.messages if found.channels[m.channel_id].topic == Topic.EPISODE_END]
                if len(ends) >= 2:
                    break
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    survived = len(ends)
    assert not out.exists(), "a log cut short never appears under its final name"
    report = recover(partial, tmp_path / "saved.mcap")
    assert report.episodes_kept >= survived >= 2
    assert report.episodes_lost <= 1
    saved = episodes(tmp_path / "saved.mcap")
    assert [e.start.episode for e in saved] == list(range(report.episodes_kept))
    assert replay(tmp_path / "saved.mcap", episode=0, verify=True).divergence is None
    assert json.dumps(info(tmp_path / "saved.mcap"))


def test_scene_entities_expire_and_each_episode_clears_the_last(log3: Path):
    """Foxglove drops what is not redrawn: vehicles and plans live 1.5 decisions; an episode's first scene deletes all."""
    from foxglove_schemas_protobuf.SceneEntityDeletion_pb2 import SceneEntityDeletion

    scenes = [m for _, _, m in iter_messages(log3, [Topic.SCENE])]
    firsts = [u for u in scenes if any(e.id == "lanes" for e in u.entities)]
    assert len(firsts) == 3, "one lane drawing per episode"
    assert all([d.type for d in u.deletions] == [SceneEntityDeletion.ALL] for u in firsts)
    assert not any(u.deletions for u in scenes if u not in firsts)
    decision_s = 1.0 / load_scenario("highway").timing.decision_hz
    for u in scenes:
        for e in u.entities:
            life_s = e.lifetime.seconds + e.lifetime.nanos / 1e9
            assert life_s == (0.0 if e.id == "lanes" else pytest.approx(1.5 * decision_s)), e.id


def test_export_npz_is_imitation_s_transitions_of_the_dataset(log3: Path, tmp_path: Path):
    from drive_il.recording.export import export_npz

    out = tmp_path / "t.npz"
    n = export_npz([log3], out)
    data, arrays = load_dataset([log3]), np.load(out)
    assert n == len(data) == len(arrays["obs"]) and arrays["dones"].sum() == len(data.episodes)
    order = np.lexsort((data.step, data.episode))
    assert np.array_equal(arrays["obs"], data.observations[order])
    assert np.array_equal(arrays["acts"], data.label_meta[order])
    steps_on = ~arrays["dones"]
    assert np.array_equal(arrays["next_obs"][steps_on], arrays["obs"][1:][steps_on[:-1]])
    assert set(arrays["infos_seed"].tolist()) == {1, 2, 3}


def test_the_doctor_passes_every_log_drive_il_writes_and_fails_damaged_ones(log3: Path, tmp_path: Path):
    from drive_il.recording.doctor import MAGIC, check_log, split_records

    assert check_log(log3) == []
    data = log3.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    assert "cut short" in check_log(cut)[0]
    recover(cut, tmp_path / "recovered.mcap")
    assert check_log(tmp_path / "recovered.mcap") == [], "a recovered log is sound"
    records, _ = split_records(data, len(MAGIC), len(data) - len(MAGIC))
    chunk = next(r for r in records if r.opcode == 6)
    flipped = bytearray(data)
    flipped[chunk.offset + 9 + 60] ^= 0xFF
    (tmp_path / "flipped.mcap").write_bytes(bytes(flipped))
    assert any("CRC" in p or "decompress" in p for p in check_log(tmp_path / "flipped.mcap"))
    index = next(r for r in records if r.opcode == 7)
    moved = bytearray(data)
    moved[index.offset + 9 + 4 + 4 + 8 + 2] ^= 0x01  # an index entry's message offset
    (tmp_path / "index.mcap").write_bytes(bytes(moved))
    assert any("message index" in p for p in check_log(tmp_path / "index.mcap"))


def test_logs_check_exits_1_on_a_problem(log3: Path, tmp_path: Path, capsys):
    from drive_il.cli.main import main

    assert main(["logs", "check", str(log3)]) == 0
    broken = tmp_path / "broken.mcap"
    broken.write_bytes(log3.read_bytes()[:-100])
    assert main(["logs", "check", str(log3), str(broken)]) == 1
    assert "broken.mcap: 1 problem(s)" in capsys.readouterr().out


def test_a_missing_log_whose_parts_exist_names_them(tmp_path: Path, log3: Path):
    for k in range(2):
        (tmp_path / f"demos_part{k}.mcap").write_bytes(log3.read_bytes())
    with pytest.raises(
        LogError, match=r"no such file \(a collection with several workers writes parts: .*demos_part0"
    ):
        load_dataset([tmp_path / "demos.mcap"])
    with pytest.raises(LogError, match=r"no such file$"):
        load_dataset([tmp_path / "other.mcap"])
