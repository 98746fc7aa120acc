"""Shared test helpers: hand-built worlds (no simulator, every array filled, one straight lane), and a tiny
real SUMO road written into a temporary folder."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import partial
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml
from hypothesis import strategies as st

from drive_il.sim.world import IDMParameters, Lane, VehicleStates, World

LANE = Lane(
    id=0,
    key="a->b:0",
    segment="a->b",
    index_in_segment=0,
    centerline_m=np.array([[0.0, 0.0], [1000.0, 0.0]]),
    width_m=4.0,
    speed_limit_mps=30.0,
    length_m=1000.0,
)


def _column(values: Sequence[float] | None, n: int, default: float) -> np.ndarray:
    if values is None:
        return np.full(n, default, dtype=np.float64)
    out = np.asarray(values, dtype=np.float64)
    assert out.shape == (n,), f"expected {n} values, got {out.shape}"
    return out


def build_world(
    positions: Sequence[Sequence[float]],
    headings: Sequence[float] | None = None,
    speeds: Sequence[float] | None = None,
    *,
    lengths: Sequence[float] | None = None,
    widths: Sequence[float] | None = None,
    lateral_offsets: Sequence[float] | None = None,
    lane_headings: Sequence[float] | None = None,
    step: int = 0,
) -> World:
    """A world with one vehicle per row of ``positions`` [m] (row 0 the ego), 5 m x 2 m by default."""
    position = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    n = position.shape[0]
    nan = np.full(n, np.nan)
    idm = IDMParameters(
        desired_speed_mps=nan.copy(),
        comfort_accel_mps2=nan.copy(),
        time_headway_s=nan.copy(),
        min_gap_m=nan.copy(),
        max_accel_mps2=nan.copy(),
        comfort_decel_mps2=nan.copy(),
        delta=nan.copy(),
        politeness=nan.copy(),
        lane_change_min_gain_mps2=nan.copy(),
        lane_change_max_braking_mps2=nan.copy(),
    )
    vehicles = VehicleStates(
        id=np.arange(n, dtype=np.int64),
        position_m=position,
        heading_rad=_column(headings, n, 0.0),
        speed_mps=_column(speeds, n, 0.0),
        length_m=_column(lengths, n, 5.0),
        width_m=_column(widths, n, 2.0),
        lane_id=np.zeros(n, dtype=np.int32),
        lane_longitudinal_m=position[:, 0].copy(),
        lateral_offset_m=_column(lateral_offsets, n, 0.0),
        lane_heading_rad=_column(lane_headings, n, 0.0),
        target_lane_id=np.full(n, -1, dtype=np.int32),
        target_speed_mps=nan.copy(),
        crashed=np.zeros(n, dtype=bool),
        on_road=np.ones(n, dtype=bool),
        idm=idm,
    )
    return World(time_s=float(step), step=step, vehicles=vehicles, lanes=(LANE,))


@pytest.fixture
def make_world() -> Callable[..., World]:
    """:func:`build_world`, for tests: ``make_world(positions, headings=None, speeds=None, ...)``."""
    return build_world


NODES = '<nodes><node id="A" x="0" y="0"/><node id="B" x="300" y="0"/><node id="C" x="600" y="0"/></nodes>'
EDGES = """<edges>
  <edge id="AB" from="A" to="B" numLanes="2" speed="25" width="3.5"/>
  <edge id="BC" from="B" to="C" numLanes="2" speed="25" width="3.5"/>
</edges>"""
TYPES = """<vType id="car" carFollowModel="IDM" accel="2" decel="4.5" tau="1.2" minGap="2.5" length="4.8"
               width="1.8" speedFactor="normc(0.9,0.1,0.6,1.2)"/>
  <vType id="ego" carFollowModel="IDM" accel="2" decel="4.5" tau="1.2" minGap="2.5" length="4.8" width="1.8"/>
  <route id="main" edges="AB BC"/>"""
FLOWS = '<flow id="f" type="car" route="main" begin="0" end="600" probability="0.3" departLane="random"/>'


def write_sumo_scenario(tmp: Path, *, demand: str = FLOWS, space: str = "discrete_meta", **ego) -> Path:
    """A two-lane, 600 m SUMO road built from plain XML in ``tmp`` (quick to load), and its scenario file."""
    (tmp / "road.nod.xml").write_text(NODES)
    (tmp / "road.edg.xml").write_text(EDGES)
    (tmp / "road.rou.xml").write_text(f"<routes>\n  {TYPES}\n  {demand}\n</routes>")
    doc = {
        "name": "tiny",
        "description": "two lanes, 600 m",
        "backend": "sumo",
        "sumo": {
            "network": "road.nod.xml",
            "edges": "road.edg.xml",
            "routes": ["road.rou.xml"],
            "cache_dir": str(tmp / "cache"),
            "duration_s": 6,
            "decision_hz": 1,
            "ego": {
                "route": ["AB", "BC"],
                "depart_time_s": 10,
                "depart_pos": "60",
                "depart_lane": "1",
                **ego,
            },
        },
        "action": {
            "space": space,
            **({"target_speeds_mps": [15, 20, 25]} if space == "discrete_meta" else {}),
        },
        "seeds": {
            "train": {"start": 0, "count": 10},
            "eval": {"start": 100, "count": 10},
            "validation": {"start": 200, "count": 10},
        },
    }
    path = tmp / "tiny.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.fixture
def sumo_scenario_file(tmp_path: Path) -> Callable[..., Path]:
    """:func:`write_sumo_scenario` into ``tmp_path``: ``sumo_scenario_file(demand=..., space=..., **ego)``."""
    return partial(write_sumo_scenario, tmp_path)


# --------------------------------------------------------------------------- mutations for property tests

text = st.text(alphabet=st.characters(blacklist_categories=("Cs",)), max_size=12)
values = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.integers(min_value=-3, max_value=100),
    st.floats(allow_nan=True, allow_infinity=True),
    text,
    st.sampled_from(
        ["highway", "sumo", "kinematics", "lidar", "discrete_meta", "continuous", "cuda:0", "../x"]
    ),
    st.lists(st.integers(min_value=-5, max_value=50), max_size=3),
    st.dictionaries(text, st.integers(min_value=-5, max_value=5), max_size=2),
)


def key_paths(node, prefix=()) -> list[tuple]:
    """Every key path into a YAML document (dict keys and list indices)."""
    out = []
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for key, child in items:
        out.append((*prefix, key))
        out += key_paths(child, (*prefix, key))
    return out


def mutate(doc, path: tuple, op: str, value):
    *parents, last = path
    node = doc
    for key in parents:
        node = node[key]
    if op == "drop":
        del node[last]
    elif op == "replace":
        node[last] = value
    else:  # retype: the same value spelled as a string, a list or a mapping
        node[last] = {"str": str(node[last]), "list": [node[last]], "map": {"value": node[last]}}[op]


def apply_mutations(doc, data, *, at_least: int = 0, at_most: int = 3) -> None:
    """Mutate ``doc`` in place ``at_least`` to ``at_most`` times, each step drawn from hypothesis ``data``."""
    for _ in range(data.draw(st.integers(min_value=at_least, max_value=at_most))):
        candidates = key_paths(doc)
        if not candidates:
            return
        op = data.draw(st.sampled_from(["drop", "replace", "replace", "str", "list", "map"]))
        mutate(doc, data.draw(st.sampled_from(candidates)), op, data.draw(values))


@pytest.fixture
def mutations() -> SimpleNamespace:
    """The document mutations of the property tests (dropped, replaced, retyped keys; out-of-range values)."""
    return SimpleNamespace(apply=apply_mutations, mutate=mutate, values=values)


def collect_log(folder: Path, scenario: str, episodes: int, seed: int, policy: str = "expert") -> Path:
    """``episodes`` episodes from ``seed`` on, labelled by the expert, through the real ``collect`` command."""
    from drive_il.cli.main import main

    log = folder / f"{scenario}-{policy}-{seed}.mcap"
    args = ["collect", scenario, "--policy", policy, "--episodes", str(episodes), "--seed", str(seed)]
    assert main([*args, "--out", str(log), "--no-scene"]) == 0
    return log


@pytest.fixture(scope="session")
def collect() -> Callable[..., Path]:
    """:func:`collect_log`, for tests: ``collect(folder, scenario, episodes, seed, policy="expert")``."""
    return collect_log
