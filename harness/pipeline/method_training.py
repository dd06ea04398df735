"""The train phase of a run: a method that learns is trained on training seeds before the
protocol, through the run's executor, and the models it makes go to every evaluation
worker through its config. A resumed run (or a trial session) reuses what was trained."""

from __future__ import annotations

import itertools
import json
import re
from dataclasses import replace
from pathlib import Path
from typing import Any

from harness.kernel.catalog import METHODS
from harness.pipeline.kept_jobs import KeptJobs
from harness.pipeline.plan import Plan
from harness.runtime.episode.method_api import TrainContext
from harness.runtime.episode.protocol import seed_use
from harness.runtime.execution.executors import SerialSession, Session
from harness.runtime.records.progress import job_label, tracked
from harness.runtime.records.tracking import Tracker, git_commit


def training_seed(cfg: dict) -> int:
    """The seed a method trains under: `train_seed`, or the run seed when it is null. The
    evaluation cohort is the run seed's either way, so runs of one run seed and several
    training seeds are evaluated on the same starts."""
    return int(cfg["seed"] if cfg.get("train_seed") is None else cfg["train_seed"])


def registered_model_name(method: str, variant: str, task: str) -> str:
    """The Model Registry's name of a learned method's model for one task,
    `method.variant.task` (act.default.lift_can): what `base=policy` addresses with
    models:/NAME/VERSION. Registered names take letters, digits, '.', '_' and '-'."""
    return ".".join(re.sub(r"[^A-Za-z0-9_-]+", "-", part) for part in (method, variant, task))


def _register(tracker: Tracker, parent: str, tags: dict[str, str], echo):
    """TrainContext.register_model for this run: each task's model a registry version,
    tagged with what made it."""
    commit = git_commit()

    def register(artifact_path: str, task: str) -> None:
        name = registered_model_name(tags["method"], tags["variant"], task)
        version = tracker.register_model(parent, artifact_path, name,
                                         {**tags, "task": task, "commit": commit})
        if version is None:
            echo(f"not registered (the tracking server is down): {name}")
    return register


def _tracked_jobs(plan: Plan, workers: Session | SerialSession, jobs: list, bar: bool, echo,
                  kept: KeptJobs):
    """A batch of a method's training jobs on the training phase's workers, with their
    progress in the log; the kept results of jobs a killed session finished come first."""
    label = f"training {plan.worker.method}: {job_label(jobs)}"
    done, todo = kept.split(jobs)
    if done:
        echo(f"{label}: {len(done)} of {len(jobs)} finished before the run was stopped, kept")
    return tracked(itertools.chain(done, kept.run(todo, workers.run)), label, len(jobs),
                   "jobs", bar=bar, echo=echo)


def train_method(plan: Plan, cfg: dict, run_dir: Path, output_dir: Path, tracker: Tracker,
                 parent: str, tags: dict[str, str], echo
                 ) -> tuple[Plan, dict[str, float], dict[str, dict], dict[str, Any]]:
    """Train a learning method on training seeds before the protocol; the models it makes
    go to every evaluation worker through its config. A resumed run reuses them. Returns
    the plan with them, each phase's wall time, the held-out diagnostics and the cost of
    training (simulator steps, restores, demonstrations, gradient steps)."""
    done = run_dir / "train" / "report.json"
    if done.exists():
        report = json.loads(done.read_text())
        echo(f"reusing the trained {plan.worker.method} in {done.parent}")
    else:
        method = METHODS.get(plan.worker.method)(**plan.worker.method_config)
        rollouts = replace(plan.worker, method=None, method_config={})  # base and sim only
        bar = cfg.get("progress_bar", True)
        # one set of workers for every batch the method hands over (dozens for ViTaR)
        session = plan.session(rollouts)
        kept = KeptJobs(run_dir / "train" / "jobs")
        ctx = TrainContext(
            sim=plan.worker.sim, engine=plan.worker.engine, control_hz=plan.worker.control_hz,
            rollout=plan.worker.rollout, tasks=plan.tasks, seed=training_seed(cfg),
            work_dir=run_dir / "train", cache_dir=output_dir / "datasets",
            run=lambda jobs: _tracked_jobs(plan, session, list(jobs), bar, echo, kept),
            workers=session.workers,
            base=plan.worker.base, base_config=plan.worker.base_config,
            realism=plan.worker.realism,
            log_metrics=lambda m, step=None: tracker.log_metrics(parent, m, step),
            log_curve=lambda name, values: tracker.log_curve(parent, name, values),
            log_artifact=lambda p, where=None: tracker.log_path(parent, p, where),
            log_dataset=lambda p, name, digest: tracker.log_dataset(parent, p, name, digest),
            register_model=_register(tracker, parent, tags, echo))
        echo(f"training {plan.worker.method} on training seeds ({', '.join(plan.tasks)})")
        try:
            with seed_use("training"):  # what it runs here itself, too, stays off evaluation
                updates = method.learn(ctx)
        finally:
            session.close()
        report = {"updates": updates, "report": getattr(method, "report", {})}
        if kept.reused:  # this session's wall time leaves out what an earlier one trained
            report["report"].setdefault("cost", {})["reused_training_jobs"] = kept.reused
        done.parent.mkdir(parents=True, exist_ok=True)
        done.write_text(json.dumps(report, indent=2, default=float))
        tracker.client.log_artifact(parent, str(done))
    config = {**plan.worker.method_config, **report["updates"]}
    timing = dict(report["report"].get("timing", {}))
    cost = dict(report["report"].get("cost", {}))
    diagnostics = {t: r["held_out"] for t, r in report["report"].items()
                   if isinstance(r, dict) and "held_out" in r}
    return (replace(plan, worker=replace(plan.worker, method_config=config)), timing,
            diagnostics, cost)
