"""``drive-il report DIR``: ``report.html``, ``metrics.json`` and ``summary.md`` of an experiment folder.

A ``drive-il run`` folder (``run.json``, read by :mod:`.run_folder`) gets the policy table, the
findings (:mod:`.findings`), the paired comparisons, the figures (:mod:`.plots`) and the round and
gap tables (:mod:`.tables`); a folder with ``exp_weights.json``, ``select.json`` or ``horizon.json``
gets a section for each (:mod:`.experiments_report`), beside a run's or alone. Anything else is one
:class:`RunFolderError` line naming what is missing.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

from drive_il.evaluation.bootstrap import nan_to_none
from drive_il.evaluation.clips_report import clip_sections
from drive_il.evaluation.experiments_report import (
    EXPERIMENT_FILES,
    Experiments,
    experiment_sections,
    experiments_document,
    load_experiments,
)
from drive_il.evaluation.findings import comparisons, findings
from drive_il.evaluation.html import Figure, Section, markdown, page
from drive_il.evaluation.plots import budget_figure, curves_figure, rounds_figure
from drive_il.evaluation.run_folder import PolicyResult, Run, RunMeta, load_dagger_folder, load_run
from drive_il.evaluation.tables import (
    agreement_table,
    comparison_table,
    decision_table,
    num,
    policy_table,
    rounds_table,
)
from drive_il.evaluation.typed_json import RunFolderError
from drive_il.jobs import files

__all__ = ["ReportPaths", "RunFolderError", "findings", "load_run", "metrics_document", "write_report"]


@dataclass(frozen=True)
class ReportPaths:
    html: Path
    metrics_json: Path
    summary_md: Path


GAPS = (
    "Realizability gap: 1 - the student's agreement with the expert on held-out expert states (demonstrations "
    "no student trained on). There is no distribution shift there, so what remains is what the student's sensor "
    "and model cannot reproduce of the expert, plus finite data. Distribution-shift gap: held-out agreement minus "
    "the agreement on the states the student visits itself while driving (DAgger rounds only): the part DAgger's "
    "own-state labels target."
)


def _figure(uri: str | None, alt: str) -> tuple[Figure, ...]:
    return (Figure(uri, alt),) if uri else ()


def run_sections(run: Run, found: list[str], tests: list) -> list[Section]:
    """The sections of a run folder; a ``drive-il dagger`` folder (no evaluations) has its rounds only."""
    sections = [Section("Findings", bullets=tuple(found))]
    if run.policies:
        sections += [
            Section("Policies", ("Collision and off-road rates carry 95% Wilson intervals; speed, progress, return "
                                 "and min TTC 95% percentile bootstraps over episodes (min TTC: of the median).",),
                    tables=(policy_table(run),)),
            Section("Paired comparisons", ("Policies evaluated on the same seeds, compared seed by seed: exact "
                                           "McNemar on the seeds where only one collided, a paired bootstrap (2000 "
                                           "resamples of seeds) for mean speed and progress.",),
                    tables=(comparison_table(tests),) if tests else (), empty="No two final policies share seeds."),
            Section("Performance against label budget",
                    figures=_figure(budget_figure(run), "performance against label budget"), empty="No students.",
                    in_markdown=False),
        ]  # fmt: skip
    if run.rounds:
        sections.append(Section(
            "DAgger rounds", ("Round 0 is the expert's demonstrations: no takeovers, no collection. Takeovers per "
                              "driven minute carry an exact Poisson interval where the round logged the count.",),
            tables=(rounds_table(run),),
            figures=_figure(rounds_figure(run), "DAgger rounds") + _figure(curves_figure(run), "training curves")))  # fmt: skip
        sections.append(
            Section("Realizability gap and distribution-shift gap", (GAPS,), tables=(agreement_table(run),))
        )
    else:
        sections.append(Section("DAgger rounds", empty="No DAgger rounds in this run."))
    if not run.policies:
        return sections
    timing = decision_table(run)
    extra = ()
    if run.decision_time:
        extra = ("One timed decision per step, from the sensor array to the action (a student's features and "
                 "safety veto included, the simulator excluded), each policy driving alone on evaluation seeds "
                 f"{', '.join(str(s) for s in run.decision_time.seeds)}; the policy table's decide ms come from the "
                 "pooled evaluations, where the workers share the cores.",)  # fmt: skip
    sections.append(Section("Decision time", tables=(timing,) if timing else (), extra=extra,
                            empty="No expert or student to compare."))  # fmt: skip
    return sections + clip_sections(run)


def _entry(p: PolicyResult) -> dict:
    return {
        **p.summary.to_json(),
        "labels": p.labels,
        "networks": p.networks,
        "ci95": {k: list(v) for k, v in asdict(p.ci95).items()},
    }


def metrics_document(run: Run | None, tests: list, experiments: Experiments) -> dict:
    """metrics.json: every policy under its own name plus ``bc``/``dagger`` aliases, the paired
    ``comparisons``, the decision times measured alone and each experiment present."""
    doc: dict = {}
    if run is not None:
        policies = {name: _entry(p) for name, p in run.policies.items()}
        for alias, p in (("bc", run.bc), ("dagger", run.dagger)):
            if p is not None:
                policies[alias] = _entry(p)
        doc = {"scenario": run.meta.scenario, "policies": policies, "comparisons": [asdict(c) for c in tests]}
        if run.decision_time is not None:
            doc["decision_time"] = asdict(run.decision_time)
    if experiments.any:
        doc["experiments"] = experiments_document(experiments)
    return nan_to_none(doc)


def provenance(meta: RunMeta) -> str:
    """``drive-il 0.1.0 at commit abc123``: the version and commit that wrote the folder, as far as it says."""
    version = f"drive-il {meta.version}" if meta.version else "drive-il"
    return f"{version} at commit {meta.commit}" if meta.commit else f"{version}, commit unknown"


def write_report(run_dir: Path) -> ReportPaths:
    """Write ``report.html``, ``metrics.json`` and ``summary.md`` into ``run_dir`` and return their paths."""
    run_dir = Path(run_dir)
    experiments = load_experiments(run_dir)
    if (run_dir / "run.json").exists():
        run = load_run(run_dir)
    elif (run_dir / "rounds.json").exists():
        run = load_dagger_folder(run_dir)
    elif experiments.any:
        run = None
    else:
        raise RunFolderError(
            f"{run_dir / 'run.json'}: missing, and no rounds.json, {', '.join(EXPERIMENT_FILES)} either: not an "
            "experiment folder (`drive-il run`, `dagger`, `select` or `experiment horizon` writes one)"
        )
    tests = comparisons(run) if run is not None else []
    sections = run_sections(run, findings(run), tests) if run is not None else []
    sections += experiment_sections(experiments)
    if run is not None and not run.policies:
        title, header, command = (
            f"drive-il dagger: {run_dir.name}",
            f"{len(run.rounds)} rounds in {run_dir}",
            "",
        )
    elif run is not None:
        m = run.meta
        title = f"drive-il run: {m.scenario}"
        header = (f"scenario hash {m.scenario_hash}, action space {m.action_space}, sensor {m.sensor}, "
                  f"{len(m.eval_seeds)} evaluation seeds, label budgets {list(m.label_budgets)}, "
                  f"wall time {num(m.wall_time_s, 0)} s, {provenance(m)}")  # fmt: skip
        command = m.command
    else:
        title, header, command = f"drive-il experiment: {run_dir.name}", str(run_dir), ""
    paths = ReportPaths(run_dir / "report.html", run_dir / "metrics.json", run_dir / "summary.md")
    files.write_json(paths.metrics_json, metrics_document(run, tests, experiments), indent=2, allow_nan=False)
    files.write_text(paths.html, page(title, header, command, sections))
    files.write_text(paths.summary_md, markdown(title, sections))
    return paths
