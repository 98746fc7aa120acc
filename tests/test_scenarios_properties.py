"""Property: a shipped scenario with keys dropped, replaced, retyped or pushed out of range either loads
cleanly or is refused with one ``FILE: field: what is wrong`` line per problem, never with a traceback."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from drive_il.errors import ConfigError
from drive_il.scenarios import load_scenario, shipped_scenarios
from drive_il.seed_plan import main_job_plan, plan_problems

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = {name: yaml.safe_load(path.read_text()) for name, path in shipped_scenarios().items()}


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    """A scenario folder with the shipped SUMO files, so that mutated SUMO scenarios still find theirs."""
    root = tmp_path_factory.mktemp("mutated")
    shutil.copytree(next(iter(shipped_scenarios().values())).parent / "sumo", root / "sumo")
    return root


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_a_mutated_scenario_loads_or_is_refused_in_one_line_per_problem(folder, mutations, data):
    doc = yaml.safe_load(yaml.safe_dump(SHIPPED[data.draw(st.sampled_from(sorted(SHIPPED)))]))
    mutations.apply(doc, data, at_least=1)
    path = folder / "s.yaml"
    path.write_text(yaml.safe_dump(doc, allow_unicode=True))
    try:
        scenario = load_scenario(path)
        problems = plan_problems(
            main_job_plan(scenario.seeds, scenario.dagger), scenario.seeds, source=str(path)
        )
    except ConfigError as exc:
        problems = list(exc.problems)
        assert problems
    for problem in problems:
        line = str(problem)
        assert line.startswith(f"{path}: ") and len(line.splitlines()) == 1 and "Traceback" not in line, line


MUTANTS = {  # a few fixed mutants, through the real command line
    "no-road.yaml": ("highway", ("road",), "drop", None),
    "seeds-as-text.yaml": ("highway", ("seeds", "train"), "str", None),
    "huge-lanes.yaml": ("highway", ("road", "lanes"), "replace", 10**30),
    "nan-duration.yaml": ("sumo-merge", ("sumo", "duration_s"), "replace", float("nan")),
}


def test_mutants_through_the_cli_exit_2_with_no_traceback(folder, mutations):
    files = []
    for name, (scenario, path, op, value) in MUTANTS.items():
        doc = yaml.safe_load(yaml.safe_dump(SHIPPED[scenario]))
        mutations.mutate(doc, path, op, value)
        (folder / name).write_text(yaml.safe_dump(doc))
        files.append(str(folder / name))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    for args in (
        ["scenarios", "check", *files],
        ["eval", files[0], "--policy", "autopilot", "--episodes", "1"],
    ):
        result = subprocess.run([sys.executable, "-m", "drive_il.cli.main", *args], capture_output=True,
                                text=True, timeout=300, env=env)  # fmt: skip
        lines = result.stderr.strip().splitlines()
        assert result.returncode == 2 and "Traceback" not in result.stderr, result.stderr
        assert lines and all(any(line.startswith(f"{f}: ") for f in files) for line in lines), lines
    assert len(lines) == 1
