"""`harness merge`: shard folders of one run (`harness run shard=i/n`) joined into one run,
with its summary and MLflow runs, as if it had run in one piece.

    harness merge shards=[runs/x__shard0of2,runs/x__shard1of2] [run_name=x] [output_dir=runs]

The shards must be the same run (every setting equal but shard and how it was executed).
An episode in two shards is kept once when both records agree (all fields but wall time)
and is an error when they do not; an episode no shard has is named, and nothing is
written. The merged folder then goes through `harness run resume=...`: every episode is
journaled, so nothing is rerun, and the tasks, the summary (and, for a learned method, its
matched reference cohort) are logged as for any run.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass, field
from pathlib import Path

from analysis.paired_comparison import same_episode
from harness.commandline.command import Command
from harness.commandline.compose import UsageError
from harness.commandline.settings import CommandSettings
from harness.kernel.types import EpisodeRecord
from harness.pipeline.phases import Run
from harness.pipeline.plan import plan_run
from harness.pipeline.state import RunState
from harness.runtime.records.journal import Journal

HOW_IT_RAN = {"shard", "run_name", "executor", "progress_bar", "publish", "resume",
              "output_dir", "tracking"}


@dataclass
class MergeConfig(CommandSettings):
    shards: list[str] = field(default_factory=list)  # shard run folders
    run_name: str | None = None  # null: the shards' name without its __shard suffix
    output_dir: str | None = None  # null: the first shard's parent folder

    def validate(self) -> None:
        super().validate()
        if len(self.shards) < 1:
            raise UsageError("merge needs shards=[<folder>,...]: the shard runs to join")
        missing = [s for s in self.shards if not (Path(s) / "run.json").is_file()]
        if missing:
            raise UsageError(f"not run folders (no run.json): {missing}")


def _what(cfg: dict) -> dict:
    return {k: v for k, v in cfg.items() if k not in HOW_IT_RAN}


def merged_records(cfg: MergeConfig) -> tuple[dict, dict[tuple[str, int], EpisodeRecord]]:
    """The shards' common config and their records by (task, index), checked."""
    configs = [json.loads((Path(s) / "run.json").read_text())["config"] for s in cfg.shards]
    first = _what(configs[0])
    for path, c in zip(cfg.shards[1:], configs[1:]):
        diff = sorted(k for k in set(first) | set(_what(c)) if first.get(k) != c.get(k))
        if diff:
            raise UsageError(f"shard {path} is another run than {cfg.shards[0]}: "
                             f"{', '.join(diff)} differ")
    records: dict[tuple[str, int], EpisodeRecord] = {}
    for path in cfg.shards:
        journal = Journal(Path(path) / "journal.jsonl")
        try:
            for r in journal.where(lambda r: True):
                key = (r.task, r.index)
                if key in records and not same_episode(records[key], r):
                    raise UsageError(f"episode {r.task}#{r.index} differs between shards "
                                     f"(one says {records[key].stop_reason}, {path} says "
                                     f"{r.stop_reason}): the shards are not one run")
                records.setdefault(key, r)
        finally:
            journal.close()
    whole = {**configs[0], "shard": None}
    starts = {(e.task, e.index): e.seed for e in plan_run(whole).episode_jobs(whole["seed"])}
    missing = [k for k in starts if k not in records]
    if missing:
        shown = ", ".join(f"{t}#{i}" for t, i in missing[:10])
        raise UsageError(f"{len(missing)} episode(s) are in no shard: {shown}"
                         f"{' ...' if len(missing) > 10 else ''} (resume the shard that "
                         f"holds them, or give it)")
    if set(records) - set(starts) or any(records[k].seed != seed for k, seed in starts.items()):
        raise UsageError("the shards' episodes are not this run's starts")
    return whole, records


def run_merge(cfg: MergeConfig) -> int:
    whole, records = merged_records(cfg)
    first = Path(cfg.shards[0])
    name = cfg.run_name or first.name.rsplit("__shard", 1)[0]
    out = Path(cfg.output_dir) if cfg.output_dir else first.parent
    whole = {**whole, "output_dir": str(out), "run_name": name, "resume": None}
    RunState.create(out / name / "run.json", whole, name)
    journal = Journal(out / name / "journal.jsonl")
    try:
        for key in sorted(records):
            journal.append(records[key])
    finally:
        journal.close()
    trained = (first / "train" / "report.json").exists()  # a learned method
    if trained:
        keep_models(first / "train", out / name / "train")
    run = Run({**whole, "resume": name})
    run.execute()  # every phase: the journal has the episodes
    if trained:  # the merged MLflow run holds the models too (base=policy can load them)
        for model in sorted((out / name / "train").iterdir()):
            if model.suffix in (".pt", ".zip", ".json") and model.name != "report.json":
                run.tracker.log_path(run.parent, model, "models")
    return 0


def keep_models(shard_train: Path, merged_train: Path) -> None:
    """The shard's trained models copied into the merged run, which then points at its own
    copy (report.json's model_dir): the shard folders can be deleted."""
    shutil.copytree(shard_train, merged_train)
    report_path = merged_train / "report.json"
    report = json.loads(report_path.read_text())
    if "model_dir" in report.get("updates", {}):
        report["updates"]["model_dir"] = str(merged_train.resolve())
    report_path.write_text(json.dumps(report, indent=2, default=float))


COMMAND = Command("shard folders of one run (harness run shard=i/n) joined into one run,\n"
                  "its summary and MLflow runs (shards=[A,B,...] run_name=)",
                  run_merge, MergeConfig)
