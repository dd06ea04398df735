"""`harness parity`: is a result an artefact of one physics engine, and is each task's
reference in its difficulty band?

For every task and simulator, the expert and the reference run on the same starts: the
calibration seeds by default (where choices about tasks are made: a task's errors are
sized there), the evaluation cohort only with `cohort=evaluation` (to report, untuned,
the figure the tables are read from). The report gives success per cell, each adapter's
restore error (mid-grasp, max pose error after 20 replayed steps) and its speed (raw
adapter vs through the harness), prints the table, writes parity.json and logs both to
MLflow (experiment `parity`).

    harness parity                                   # every sim and task, 100 episodes
    harness parity sims=[pybullet,maniskill] episodes=20 tasks=[lift_can]
    harness parity publish=docs/results/parity.md    # ... and the table, stamped, there
    harness parity cohort=evaluation                 # the evaluation seeds (explicitly)
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import asdict, dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from analysis.stats import wilson_interval
from harness.checks.adapter_checks import raw_steps_per_second, restore_error
from harness.commandline.command import Command
from harness.commandline.compose import check_names
from harness.commandline.settings import PublishSettings, StoreSettings
from harness.kernel.catalog import SIMS
from harness.runtime.episode.protocol import (
    calibration_seed,
    eval_seed,
    load_realism,
    realism_of_task,
)
from harness.runtime.episode.simulator import make_sim
from harness.runtime.execution import executors
from harness.runtime.execution.jobs import EpisodeJob
from harness.runtime.execution.worker import WorkerSpec
from harness.tasks import TASKS

METHODS = ("expert", "reference")
BAND = (0.10, 0.60)  # the reference's target success: touch has room, and it is not hopeless
COHORTS = {"calibration": calibration_seed, "evaluation": eval_seed}
PARITY_NOTES = """Every task in every simulator, the privileged expert and the frozen
contact-blind reference on the same starts (the cohort the heading names: calibration
seeds 2,000,000 on, where task difficulty is chosen, or evaluation seeds 1,000,000 on),
each task under its suite's realism profile. Targets: expert >= 90%, reference 10-60%
(`band`). Stop reasons: `slip` (in-hand slip past the task's limit), `dropped`, `toppled`,
`misplaced` (let go away from the goal), `press` (gel press over 8 mm), `horizon` (out of
actions). Restore error: max pose-vector error after restoring a mid-grasp snapshot and
replaying 20 steps."""


@dataclass
class ParityConfig(StoreSettings, PublishSettings):
    sims: list[str] = field(default_factory=SIMS.names)
    tasks: list[str] = field(default_factory=TASKS.names)
    episodes: int = 100
    seed: int = 0  # the cohort's number within its range
    cohort: str = "calibration"  # or "evaluation": the cohort the tables are read from
    workers: int | None = None

    def validate(self) -> None:
        super().validate()
        check_names(SIMS, self.sims)
        check_names(TASKS, self.tasks)
        self.check_choice("cohort", COHORTS)
        self.check_int("episodes")
        self.check_int("workers", optional=True)


def measure_adapter(sim_name: str) -> dict[str, float]:
    sim = make_sim(sim_name)
    try:
        return {"restore_error": restore_error(sim), "raw_steps_per_s": raw_steps_per_second(sim)}
    finally:
        sim.close()


def run_parity(cfg: ParityConfig, echo=print) -> Path:
    # Each task runs under its suite's realism profile (the physical suite's under the
    # physical one), one batch of episodes per profile.
    profiles: dict[str, list[str]] = {}
    for t in cfg.tasks:
        profiles.setdefault(realism_of_task(t), []).append(t)
    cells: list[dict] = []
    adapters: dict[str, dict[str, float]] = {}
    for sim in cfg.sims:
        adapters[sim] = measure_adapter(sim)
        for profile, tasks in profiles.items():
            seed_of = COHORTS[cfg.cohort]
            specs = [EpisodeJob(t, i, seed_of(cfg.seed, i)) for t in tasks
                     for i in range(cfg.episodes)]
            for method in METHODS:
                spec = WorkerSpec(sim=sim, method=method, realism=load_realism(profile))
                records = list(executors.run("processes", spec, specs, cfg.workers))
                for task in tasks:
                    cells.append(_cell(sim, task, method, profile,
                                       [r for r in records if r.task == task]))
    report = {"config": asdict(cfg), "adapters": adapters, "cells": cells}
    out_dir = Path(cfg.output_dir) / f"parity__{datetime.now(timezone.utc):%Y%m%dT%H%M%S}"
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "parity.json").write_text(json.dumps(report, indent=2))
    table = format_parity(report)
    (out_dir / "parity.md").write_text(table + "\n")
    _log(cfg, report, out_dir)
    echo(table)
    echo(f"parity report: {out_dir / 'parity.json'}")
    cfg.publish_page(f"Parity: expert and reference in every simulator ({cfg.cohort} seeds)",
                     table, PARITY_NOTES, echo)
    return out_dir / "parity.json"


def _cell(sim: str, task: str, method: str, profile: str, recs: list) -> dict:
    k, n = sum(r.success for r in recs), len(recs)
    lo, hi = wilson_interval(k, n)
    stops = Counter(r.stop_reason for r in recs if not r.success)
    return {"sim": sim, "task": task, "method": method, "realism": profile, "successes": k,
            "episodes": n, "ci_low": lo, "ci_high": hi,
            "errors": sum(r.error is not None for r in recs),
            "seeds": [min(r.seed for r in recs), max(r.seed for r in recs)] if recs else [],
            "failures": dict(stops.most_common()),
            "steps_per_s": sum(r.steps for r in recs) / max(1e-9, sum(r.seconds for r in recs))}


def format_parity(report: dict) -> str:
    cells = {(c["sim"], c["task"], c["method"]): c for c in report["cells"]}
    cfg = report["config"]
    rows = ["| task | sim | profile | expert | reference | band | reference failures "
            "| restore error | raw steps/s | harness steps/s |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    for task in cfg["tasks"]:
        for sim in cfg["sims"]:
            e, r = cells[(sim, task, "expert")], cells[(sim, task, "reference")]
            a = report["adapters"][sim]
            fails = ", ".join(f"{k} {v}" for k, v in r.get("failures", {}).items()) or "-"
            rows.append(f"| {task} | {sim} | {r.get('realism', 'nominal')} | "
                        f"{e['successes']}/{e['episodes']} | "
                        f"{r['successes']}/{r['episodes']} | {_band(r)} | {fails} | "
                        f"{a['restore_error']:.1e} | "
                        f"{a['raw_steps_per_s']:.0f} | {r['steps_per_s']:.0f} |")
    return "\n".join(rows)


def _band(cell: dict) -> str:
    rate = cell["successes"] / max(1, cell["episodes"])
    return "below" if rate < BAND[0] else ("above" if rate > BAND[1] else "in")


def _log(cfg: ParityConfig, report: dict, out_dir: Path) -> None:
    metrics = {}
    for c in report["cells"]:
        metrics[f"parity/{c['sim']}/{c['task']}/{c['method']}_success_rate"] = (
            c["successes"] / c["episodes"])
    for sim, a in report["adapters"].items():
        metrics[f"parity/{sim}/restore_error"] = a["restore_error"]
        metrics[f"parity/{sim}/raw_steps_per_s"] = a["raw_steps_per_s"]
    cfg.log_report("parity", out_dir.name, metrics, [out_dir / "parity.md"],
                   out_dir / "parity.json")


COMMAND = Command("expert and reference in every simulator, same seeds\n"
                  "(sims=[...] tasks=[...] episodes=N workers=N publish=...)",
                  run_parity, ParityConfig)
