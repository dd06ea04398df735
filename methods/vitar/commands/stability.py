"""`harness stability`: the branch-stability protocol (the paper's tab:sensitivity b) on a
finished ViTaR run.

    harness stability                                    # latest vitar run in runs/
    harness stability run=<folder | run id | name | latest:...> repeats=3 groups=35
    harness stability run=latest:suite=physical,method=vitar publish=docs/results/stability.md

Every branch of the run's groups (its training groups, then its held-out ones, up to
`groups` per task) is executed again `repeats` times from the same restored state, repeat
r under noise stream r (0: the streams the group was collected with) and in its own random
order; the figures are in analysis/stability_figures.py. `reproduced` is the share of groups whose
repeat 0 equals the recorded group, branch for branch. One MLflow run (experiment
`stability`) holds the figures, per task and overall, and the repeated groups.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from analysis.stability_figures import stability
from harness.commandline.command import Command
from harness.commandline.settings import ExecutorSettings, PublishSettings, StoreSettings
from harness.runtime.execution import executors
from harness.runtime.records.progress import say, tracked
from methods.vitar.protocols import RepeatedGroupJob, repeat_figures
from methods.vitar.run_source import VitarSource

COLUMNS = {"groups": "Groups", "k": "K", "sd_dq": "SD(dq)", "spearman": "Spearman",
           "kendall": "Kendall", "labels": "Labels", "p_gt_b": "P>B agr.",
           "b_gt_n": "B>N agr.", "identical": "Identical", "reproduced": "Reproduced"}


@dataclass
class StabilityConfig(StoreSettings, PublishSettings, ExecutorSettings):
    run: str = "latest:method=vitar,variant=default"
    repeats: int = 3  # K
    groups: int | None = None  # per task, the first N of the run's groups (null: all)
    tasks: list[str] = field(default_factory=list)  # [] : every task of the run
    log: bool = True  # an MLflow run in experiment `stability`

    def validate(self) -> None:
        super().validate()
        self.check_int("repeats", at_least=2)
        self.check_int("groups", optional=True)


def measure(cfg: StabilityConfig, source: VitarSource, work: Path) -> dict[str, Any]:
    """Every analysed group repeated; the figures per task and over all tasks."""
    jobs, recorded = [], {}
    for task in source.tasks(cfg.tasks):
        groups, meta = source.groups(task, work)
        residuals = meta["key"]["residuals"]
        for g in groups[:cfg.groups]:
            jobs.append(RepeatedGroupJob(source.spec(task, g.index, g.seed, residuals),
                                         g.decision, g.index, cfg.repeats))
            recorded[(task, g.index)] = g.branches
    rows, per_task = [], {}
    for repeats in tracked(executors.run(cfg.executor, source.worker(), jobs, cfg.workers),
                           "repeating branch groups", len(jobs), "groups"):
        row = repeat_figures(repeats, source.vitar)
        row["reproduced"] = repeats[0].branches == recorded[(row["task"], row["index"])]
        row["repeats"] = [g.to_dict() for g in repeats]
        rows.append(row)
        per_task.setdefault(row["task"], []).append(row)

    def figures(part: list[dict]) -> dict[str, Any]:
        return {**stability(part), "reproduced": sum(r["reproduced"] for r in part) / len(part)}

    order = sorted(rows, key=lambda r: (r["task"], r["index"]))
    return {"overall": figures(rows), "tasks": {t: figures(p) for t, p in sorted(per_task.items())},
            "groups": order}


def table(result: dict[str, Any]) -> pd.DataFrame:
    rows = {**{t: f for t, f in result["tasks"].items()}, "all tasks": result["overall"]}
    frame = pd.DataFrame.from_dict(rows, orient="index")[list(COLUMNS)].rename(columns=COLUMNS)
    return frame.astype(object).map(lambda v: "-" if v is None or pd.isna(v) else
                                    (f"{v:.3f}" if isinstance(v, float) else v))


def run_stability(cfg: StabilityConfig, echo=say) -> Path:
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        source = VitarSource.find(cfg.run, cfg.output_dir, cfg.tracking_uri, work)
        echo(f"stability: {cfg.repeats} repeats of the branch groups of {source.run_name}")
        result = measure(cfg, source, work)
        result.update({"source_run": source.run_name, "source_run_id": source.run_id,
                       "repeats": cfg.repeats, "groups_per_task": cfg.groups,
                       "tags": source.describe()})
        shown = table(result)
        text = (f"Branch stability of `{source.run_name}` ({source.tags.get('sim')}, "
                f"realism {source.tags.get('realism')}): {cfg.repeats} repeats of each "
                f"group, repeat r under noise stream r, in a random order.\n\n"
                + shown.to_markdown(disable_numparse=True))
        return source.record(
            "stability", result, text, "Branch stability (tab:sensitivity b)",
            {"run": cfg.run, "repeats": cfg.repeats, "groups": cfg.groups, "tasks": cfg.tasks},
            {k: float(v) for k, v in result["overall"].items() if isinstance(v, (int, float))},
            cfg.publish, cfg.log, work, echo)


COMMAND = Command("a finished ViTaR run's branch groups repeated K times\n"
                  "(run=latest:method=vitar repeats=3 groups=N publish=)",
                  run_stability, StabilityConfig)
