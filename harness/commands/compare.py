"""`harness compare A B`: per task, is run B better, the same, or worse than run A on the
same seeds? (The statistics and thresholds: results/compare.py.)

    harness compare runs/univtac__reference__...  runs/univtac__reference__...
    harness compare <mlflow run id> <run name> output_dir=runs
    harness compare latest:method=reference,sim=pybullet latest:method=vitar
    harness compare A B alpha=0.01 margin=0.05 output=docs/results/compare_x   # .md + .json

A run is named by its folder (a path, or a name under output_dir), its MLflow run id or run
name, or `latest[:tag=value,...]`: the newest finished run whose tags match (suite, method,
sim, base, variant, seed, protocol, realism; role=matched_reference for the reference
cohort a learned method's run is paired with). Exit status: 0, or 1 when the verdict is
REGRESSED (for CI and cron), 2 for a bad argument.
"""

from __future__ import annotations

import json
import tempfile
from dataclasses import dataclass
from pathlib import Path

from harness.commands.config import UsageError
from harness.commands.publish import publish
from harness.commands.runs import client_for, download, mlflow_run
from harness.kernel.types import EpisodeRecord
from harness.runtime.journal import Journal
from results.compare import Comparison, compare_records, format_comparison


@dataclass
class CompareConfig:
    a: str = ""
    b: str = ""
    output_dir: str = "runs"
    tracking_uri: str | None = None
    alpha: float = 0.05
    margin: float = 0.10
    output: str | None = None  # a path stem: the report is written to <stem>.md and .json

    def validate(self) -> None:
        if not self.a or not self.b:
            raise UsageError("compare needs two runs: harness compare A B [KEY=VALUE ...]")
        if not 0 < self.alpha < 1:
            raise UsageError(f"alpha must be in (0, 1), got {self.alpha!r}")
        if not 0 <= self.margin <= 1:
            raise UsageError(f"margin must be in [0, 1], got {self.margin!r}")


@dataclass
class LoadedRun:
    label: str  # how the report names it
    records: dict[str, list[EpisodeRecord]]  # task: episodes


def _from_folder(folder: Path) -> LoadedRun:
    journal = Journal(folder / "journal.jsonl")
    try:
        by_task: dict[str, list[EpisodeRecord]] = {}
        for r in journal.where(lambda r: True):
            by_task.setdefault(r.task, []).append(r)
    finally:
        journal.close()
    if not by_task:
        raise UsageError(f"run folder {folder} has no journaled episodes")
    return LoadedRun(folder.name, by_task)


def _from_mlflow(client, run) -> LoadedRun:
    children = client.search_runs(
        [run.info.experiment_id],
        filter_string=f"tags.mlflow.parentRunId = '{run.info.run_id}'")
    by_task: dict[str, list[EpisodeRecord]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for c in children:
            task = c.data.tags.get("task")
            if task is None:
                continue
            path = download(client, c.info.run_id, "episodes.json", Path(tmp) / c.info.run_id)
            by_task[task] = [EpisodeRecord.from_dict(d)
                             for d in json.loads(Path(path).read_text())]
    if not by_task:
        raise UsageError(f"MLflow run {run.info.run_id} ({run.info.run_name}) has no task "
                         f"runs with episodes")
    return LoadedRun(run.info.run_name or run.info.run_id, dict(sorted(by_task.items())))


def load_run(ref: str, cfg: CompareConfig) -> LoadedRun:
    """A run's episodes by task, from whatever names it (the module's docstring)."""
    if not ref.startswith("latest"):
        for folder in (Path(ref), Path(cfg.output_dir) / ref):
            if (folder / "journal.jsonl").exists():
                return _from_folder(folder)
    client = client_for(cfg.output_dir, cfg.tracking_uri)
    folders = sorted(p.parent.name for p in Path(cfg.output_dir).glob("*/journal.jsonl"))
    hint = f"; nor a run folder (runs under {cfg.output_dir}: {', '.join(folders) or 'none'})"
    return _from_mlflow(client, mlflow_run(client, ref, hint))


def compare_runs(cfg: CompareConfig) -> tuple[Comparison, str]:
    a, b = load_run(cfg.a, cfg), load_run(cfg.b, cfg)
    try:
        comparison = compare_records(a.records, b.records, cfg.alpha, cfg.margin)
    except ValueError as exc:
        raise UsageError(f"cannot compare {a.label} with {b.label}: {exc}") from exc
    return comparison, format_comparison(comparison, a.label, b.label)


def run_compare(cfg: CompareConfig) -> int:
    comparison, text = compare_runs(cfg)
    print(text)
    if cfg.output:
        stem = Path(cfg.output)
        publish(stem.with_suffix(".md"), f"Comparison: {cfg.a} vs {cfg.b}", text,
                f"harness compare {cfg.a} {cfg.b}")
        stem.with_suffix(".json").write_text(json.dumps(
            {"a": cfg.a, "b": cfg.b, **comparison.to_dict()}, indent=2, sort_keys=True))
    return 1 if comparison.regressed else 0


CONFIG, RUN = CompareConfig, run_compare
POSITIONAL = ("a", "b")  # harness compare A B [KEY=VALUE ...]
