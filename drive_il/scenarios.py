"""Finding and loading scenarios: a shipped name or a path in, a fully validated :class:`Scenario` out.

Apart from :mod:`drive_il.config` because loading runs the backend's own checks (an
environment id highway-env knows, SUMO files that exist and fit together), which live with
the simulators; the typed configuration itself imports nothing from them.
"""

from __future__ import annotations

from pathlib import Path

from drive_il.config import Scenario, did_you_mean, parse_scenario
from drive_il.errors import ConfigError, Problem
from drive_il.sim.factory import check_scenario

SCENARIO_DIR = Path(__file__).resolve().parent.parent / "scenarios"
"""Where the shipped scenarios live (a source checkout's ``scenarios/``)."""


def shipped_scenarios() -> dict[str, Path]:
    """Shipped scenario names to their files."""
    if not SCENARIO_DIR.is_dir():
        return {}
    return {p.stem: p for p in sorted(SCENARIO_DIR.glob("*.yaml"))}


def resolve_scenario_path(name_or_path: str) -> Path:
    """A path to an existing file, or the name of a shipped scenario."""
    path = Path(name_or_path)
    if path.is_file():
        return path
    shipped = shipped_scenarios()
    if name_or_path in shipped:
        return shipped[name_or_path]
    hint = did_you_mean(name_or_path, list(shipped))
    raise ConfigError(
        [Problem(name_or_path, "", f"no such file or shipped scenario{hint} (shipped: {', '.join(shipped)})")]
    )


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Read, parse and fully validate a scenario, including the backend's own checks."""
    path = resolve_scenario_path(str(name_or_path))
    scenario = parse_scenario(path.read_text(encoding="utf-8", errors="replace"), source=str(path))
    problems = [Problem(str(path), f, m) for f, m in check_scenario(scenario)]
    if problems:
        raise ConfigError(problems)
    return scenario
