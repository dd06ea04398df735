"""`harness multiscale`: the held-out multiscale protocol (the paper's tab:multiscale_scaling)
on a finished ViTaR run.

    harness multiscale                                   # latest vitar run in runs/
    harness multiscale run=<vitar run> no_tactile_run=latest:method=vitar,variant=wo_tac
    harness multiscale states=35 repeats=3 publish=docs/results/multiscale.md

Held-out decision states: the contact events of the base's runs on training seeds no
collection of the run used (MULTISCALE_SEED_OFFSET onwards), in rollout order, up to
`states` per task where the run's selector picks a residual. At each, the direction u* is
fixed and executed at every scale of A = {0.25, 0.5, 0.75, 1.0}, each `repeats` times
(repeat r under noise stream r, scales in a random order per repeat), with the run's
intervention, continuation and safety rules. The run's scale model predicts alpha from
decision-time inputs; `no_tactile_run` (a use_z=false run with the same dictionary) adds
the "No fine tactile" row on the same states and directions. Figures:
analysis/multiscale_figures.py. One MLflow run (experiment `multiscale`) holds them, per
task and overall, and every state.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from analysis.multiscale_figures import FIXED, ORACLE, multiscale
from harness.commandline.command import Command
from harness.commandline.compose import UsageError
from harness.commandline.settings import ExecutorSettings, PublishSettings, StoreSettings
from harness.runtime.episode.protocol import train_seed
from harness.runtime.execution import executors
from harness.runtime.records.progress import say, tracked
from methods.vitar.policy import TaskPolicy
from methods.vitar.protocols import (
    MULTISCALE_SEED_OFFSET,
    SCALES,
    ScaleStatesJob,
    scale_figures,
)
from methods.vitar.run_source import VitarSource

VITAR, NO_TACTILE = "vitar", "no_tactile"
ROWS = {FIXED: "Fixed-1.0", NO_TACTILE: "No fine tactile", VITAR: "ViTaR scaling",
        ORACLE: "Discrete oracle"}
COLUMNS = {"states": "States", "exact": "Exact", "w1": "W1", "error": "Error",
           "regret": "Regret", "success": "Success", "unsafe": "Unsafe."}


@dataclass
class MultiscaleConfig(StoreSettings, PublishSettings, ExecutorSettings):
    run: str = "latest:method=vitar,variant=default"
    no_tactile_run: str | None = None  # a use_z=false ViTaR run: the "No fine tactile" row
    states: int = 35  # per task: held-out states where the selector picks a residual
    repeats: int = 3
    max_rollouts: int = 200  # per task: a task whose selector rarely intervenes stops here
    tasks: list[str] = field(default_factory=list)  # [] : every task of the run
    log: bool = True  # an MLflow run in experiment `multiscale`

    def validate(self) -> None:
        super().validate()
        for key in ("states", "repeats", "max_rollouts"):
            self.check_int(key)


def _models(source: VitarSource, other: VitarSource | None, task: str,
            work: Path) -> tuple[tuple[str, str], ...]:
    """(name, policy file) of the scale models; the run's own first (it chooses u*)."""
    mine = source.model(task, work / "vitar")
    models = [(VITAR, str(mine))]
    if other is not None:
        theirs = other.model(task, work / "no_tactile")
        a, b = TaskPolicy.load(mine), TaskPolicy.load(theirs)
        if not np.array_equal(a.residuals, b.residuals):
            raise UsageError(f"no_tactile_run {other.run_name} has another residual "
                             f"dictionary than {source.run_name} on {task}: the same u* "
                             f"cannot be scaled by both")
        if b.cfg.use_z:
            raise UsageError(f"no_tactile_run {other.run_name} uses z (use_z=true); give a "
                             f"use_z=false run (variant wo_tac)")
        models.append((NO_TACTILE, str(theirs)))
    return tuple(models)


def collect(cfg: MultiscaleConfig, source: VitarSource, task: str,
            models: tuple[tuple[str, str], ...]) -> tuple[list[dict], int]:
    """The task's first `states` states with a residual (rollout order), and how many
    rollouts were run; rollouts are added in batches until enough are found."""
    per = source.vitar.branches.decisions_per_episode
    found: list[dict] = []
    nxt = 0
    while sum(s["choice"] != 0 for s in found) < cfg.states and nxt < cfg.max_rollouts:
        missing = cfg.states - sum(s["choice"] != 0 for s in found)
        n = min(cfg.max_rollouts - nxt, max(2, -(-missing // per) * 2))
        seeds = [train_seed(int(source.config["seed"]), MULTISCALE_SEED_OFFSET + r)
                 for r in range(nxt, nxt + n)]
        jobs = [ScaleStatesJob(source.spec(task, r, seed, ()), models, SCALES, cfg.repeats)
                for r, seed in zip(range(nxt, nxt + n), seeds)]
        results = executors.run(cfg.executor, source.worker(), jobs, cfg.workers)
        for states in tracked(results, f"multiscale states of {task}", len(jobs), "rollouts"):
            found += [scale_figures(s, source.vitar) for s in states]
        nxt += n
    found.sort(key=lambda s: s["index"])
    kept, residual = [], 0
    for s in found:  # up to the states-th state with a residual, in rollout order
        if residual == cfg.states:
            break
        kept.append(s)
        residual += s["choice"] != 0
    return kept, nxt


def table(result: dict[str, Any]) -> pd.DataFrame:
    rows = {label: result["overall"][k] for k, label in ROWS.items() if k in result["overall"]}
    frame = pd.DataFrame.from_dict(rows, orient="index")
    shown = frame[list(COLUMNS)].rename(columns=COLUMNS)
    shown["States"] = shown["States"].astype(int)
    shown = shown.astype(object).map(lambda v: f"{v:.3f}" if isinstance(v, float) else v)
    shown["Success vs Fixed-1.0"] = [f"{r.vs_fixed:+.3f} [{r.vs_fixed_low:+.3f}, "
                                     f"{r.vs_fixed_high:+.3f}]" for r in frame.itertuples()]
    return shown


def run_multiscale(cfg: MultiscaleConfig, echo=say) -> Path:
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        source = VitarSource.find(cfg.run, cfg.output_dir, cfg.tracking_uri, work / "a")
        other = (VitarSource.find(cfg.no_tactile_run, cfg.output_dir, cfg.tracking_uri,
                                  work / "b") if cfg.no_tactile_run else None)
        names = [VITAR] + ([NO_TACTILE] if other else [])
        per_task, every, rollouts = {}, [], {}
        for task in source.tasks(cfg.tasks):
            states, rollouts[task] = collect(cfg, source, task,
                                             _models(source, other, task, work))
            every += states
            if any(s["choice"] != 0 for s in states):
                per_task[task] = multiscale(states, SCALES, names)
        result = {"overall": multiscale(every, SCALES, names), "tasks": per_task,
                  "states": every, "rollouts": rollouts, "scales": list(SCALES),
                  "decision_states": len(every),
                  "residual_share": float(np.mean([s["choice"] != 0 for s in every])),
                  "source_run": source.run_name,
                  "no_tactile_run": other.run_name if other else None,
                  "repeats": cfg.repeats, "tags": source.describe()}
        shown = table(result)
        text = (f"Held-out multiscale evaluation of `{source.run_name}` "
                f"({source.tags.get('sim')}, realism {source.tags.get('realism')})"
                + (f", no-tactile scale model from `{other.run_name}`" if other else "")
                + f": {len(every)} held-out decision states, of which the selector picked "
                f"a residual at {result['residual_share']:.0%}; at each of those, the "
                f"direction at every scale of {list(SCALES)}, {cfg.repeats} repeats.\n\n"
                + shown.to_markdown(disable_numparse=True))
        return source.record(
            "multiscale", result, text,
            "Held-out multiscale evaluation (tab:multiscale_scaling)",
            {"run": cfg.run, "states": cfg.states, "repeats": cfg.repeats, "tasks": cfg.tasks,
             "no_tactile_run": cfg.no_tactile_run},
            {f"{row}/{k}": v for row, figs in result["overall"].items() for k, v in figs.items()},
            cfg.publish, cfg.log, work, echo)


COMMAND = Command("a ViTaR run's scale model on held-out states against every scale of A\n"
                  "(run= no_tactile_run= states=35 repeats=3)",
                  run_multiscale, MultiscaleConfig)
