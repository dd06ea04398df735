"""A `harness run` as an object with explicit phases:

    prepare   the plan (every value validated: nothing is written before it passes), the
              run folder and its run.json, the tracker and the parent MLflow run
    train     a method that learns, on training seeds (reused on resume)
    evaluate  the episodes through the executor, each journaled the moment it finishes,
              a child MLflow run per task as soon as its episodes are all in
    extras    a learned method's matched reference and diagnostics; episode videos
    finish    summary.json, the parent run's metrics, the printed and published tables

`execute()` runs them in order; a command that needs less composes fewer (the nightly
gate needs no extras). A killed run resumes from its journal (`resume=<run name>`):
finished episodes are never re-run or duplicated, so the final numbers equal an
uninterrupted run's.
"""

from __future__ import annotations

import json
import time
from collections import Counter
from dataclasses import replace
from pathlib import Path
from typing import Any

from analysis.stats import matched_start, summarise
from harness.commandline.publish import publish
from harness.kernel.catalog import METHODS
from harness.pipeline.matched import log_matched_reference, matched_reference
from harness.pipeline.method_training import train_method, training_seed
from harness.pipeline.plan import ConfigError, Plan, name_variant, plan_run, prepare_base
from harness.pipeline.state import RunState, default_run_name, resolve_resume
from harness.pipeline.summary import build_summary, parent_metrics, run_doc, run_tables
from harness.pipeline.videos import record_videos
from harness.runtime.records.journal import Journal
from harness.runtime.records.machine_load import LoadSampler
from harness.runtime.records.numerics import (
    numerics_fingerprint,
    numerics_id,
    portable_mismatch,
)
from harness.runtime.records.outbox import OUTBOX, pending
from harness.runtime.records.progress import Progress, say
from harness.runtime.records.tracking import Tracker, resolve_tracking_uri


class Run:
    """One run of a suite: a method, a base and a simulator on the protocol's starts."""

    def __init__(self, cfg: dict[str, Any], echo=say) -> None:
        self.cfg, self.echo = cfg, echo
        self.output_dir = Path(cfg["output_dir"])
        self.timing: dict[str, float] = {}  # each phase's wall time, for the summary
        self.diagnostics: dict[str, dict] = {}  # a learned method's held-out figures
        self.summary: dict[str, Any] = {}
        self.learned = False  # a method that learned (its report has phase times)
        self.cost: dict[str, Any] = {}  # what training cost (a learned method's report)

    def execute(self) -> Path:
        """Every phase, in order; the path of summary.json."""
        self.prepare()
        load = LoadSampler(earlier=self.state.data.get("machine_load")).start()
        try:
            self.train()
            self.evaluate()
            self.extras()
        finally:
            figures = load.stop()
        # what else ran beside it: its wall times are its own only on an unshared machine
        self.summary["machine_load"] = self.state.data["machine_load"] = figures
        return self.finish()

    # ------------------------------------------------------------------ prepare
    def prepare(self) -> None:
        """The plan, the run folder (or the resumed one) and the parent MLflow run."""
        cfg = self.cfg
        resumed = bool(cfg.get("resume"))
        if resumed:
            self.run_dir = resolve_resume(self.output_dir, str(cfg["resume"]))
            self.state = RunState.load(self.run_dir / "run.json")
            saved = self.state.data["config"]
            saved["executor"] = cfg["executor"]  # how to run may change; what to run may not
            saved["progress_bar"] = cfg.get("progress_bar", True)
            saved["publish"] = cfg.get("publish")
            self.cfg = cfg = saved
            self.plan = plan_run(cfg)
        else:
            self.plan = plan_run(cfg)
            name_variant(cfg)
            name = cfg.get("run_name") or default_run_name(cfg, self.plan.shard)
            self.run_dir = self.output_dir / name
        mismatch = portable_mismatch(cfg.get("portable") or "off")
        if mismatch:
            raise ConfigError(mismatch)
        self.tracker = Tracker(resolve_tracking_uri(cfg["tracking"].get("uri"), self.output_dir),
                               self.output_dir, self.run_dir / OUTBOX)
        # a learned base's models are found before anything is written: a bad base.model
        # leaves no run folder behind
        self.plan = prepare_base(self.plan, self.tracker.uri, self.output_dir / "bases")
        if not resumed:
            self.state = RunState.create(self.run_dir / "run.json", cfg, name)
        self.run_name = self.state.data["run_name"]
        if str(self.state.data.get("parent_run_id") or "").startswith("offline-") and \
                pending(self.run_dir / OUTBOX):
            raise ConfigError(f"run {self.run_name} has MLflow writes waiting from when its "
                              f"tracking server was down: send them first with harness sync "
                              f"{self.run_dir}")
        self.exp_id = self.tracker.experiment(self.plan.suite.name)
        self.tags = run_tags(cfg, self.plan)
        if not self.state.data["parent_run_id"]:
            self.state.data["parent_run_id"] = self.tracker.start_parent(
                self.exp_id, self.run_name, cfg, self.tags)
            self.state.save()
        self.parent = self.state.data["parent_run_id"]

    # ------------------------------------------------------------------ train
    def train(self) -> None:
        """A method that learns, trained (or its models reused); its models go to every
        evaluation worker through the plan."""
        if not METHODS.get(self.plan.worker.method).trains:
            return
        self.plan, self.timing, self.diagnostics, self.cost = train_method(
            self.plan, self.cfg, self.run_dir, self.output_dir, self.tracker, self.parent,
            self.tags, self.echo)
        self.learned = bool(self.timing)

    # ------------------------------------------------------------------ evaluate
    def evaluate(self) -> None:
        """The protocol's episodes not yet journaled, a child MLflow run per finished task."""
        cfg, state, echo = self.cfg, self.state, self.echo
        self.journal = journal = Journal(self.run_dir / "journal.jsonl")
        self.wanted = self.plan.episode_jobs(cfg["seed"])
        self.expected = Counter(e.task for e in self.wanted)  # a shard has a share of each
        self.plan = replace(self.plan, tasks=tuple(t for t in self.plan.tasks
                                                   if self.expected[t]))
        todo = [e for e in self.wanted if not journal.done((e.task, e.index))]
        if len(todo) < len(self.wanted):
            echo(f"resuming {self.run_name}: {len(self.wanted) - len(todo)} of "
                 f"{len(self.wanted)} episodes already journaled")
        # A resumed run's evaluation time is its sessions' sum: each session saves its own
        # with every finished task (a killed session's unfinished task is not counted).
        earlier_s = float(state.data.get("evaluation_s", 0.0))

        def per_task() -> str:  # each task's count, for the progress line in a log
            return ", ".join(f"{t} {len(journal.for_task(t))}/{self.expected[t]}"
                             for t in self.plan.tasks)

        t0 = time.perf_counter()
        bar = Progress(f"evaluating {self.plan.worker.method}", len(self.wanted),
                       len(self.wanted) - len(todo), bar=cfg.get("progress_bar", True),
                       echo=echo, detail=per_task)
        since = lambda: earlier_s + time.perf_counter() - t0  # this session and the earlier ones
        try:
            self._log_finished_tasks(bar, since)
            for rec in self.plan.execute(self.plan.worker, todo):
                journal.append(rec)
                bar.update(1)
                if rec.error:
                    bar.write(f"episode {rec.task}#{rec.index} raised: "
                              f"{rec.error.splitlines()[0]}")
                self._log_finished_tasks(bar, since)
        except KeyboardInterrupt:
            bar.close()
            journal.close()
            echo(f"interrupted: {len(journal.records)} episodes are journaled; continue "
                 f"with\n  harness run resume={self.run_name} output_dir={self.output_dir}")
            raise
        bar.close()
        wall = time.perf_counter() - t0
        journal.close()
        self.summary = build_summary(self.plan, cfg, state, journal, self.tracker.uri, wall)
        state.data["evaluation_s"] = earlier_s + wall
        state.save()
        self.timing["evaluation_s"] = state.data["evaluation_s"]
        self.summary["timing"] = self.timing
        if self.cost:
            self.summary["training_cost"] = self.cost

    def _log_finished_tasks(self, bar: Progress, since) -> None:
        """A child MLflow run for each task whose episodes are all journaled (once)."""
        state = self.state
        for t in self.plan.tasks:
            recs = self.journal.for_task(t)
            if len(recs) == self.expected[t] and t not in state.data["children"]:
                stats = summarise(recs)
                state.data["children"][t] = self.tracker.log_task(
                    self.exp_id, self.parent, self.run_name, t, stats, recs, self.tags,
                    self.cfg)
                bar.write(f"{t}: {stats['successes']}/{stats['episodes']} successes, "
                          f"{stats['unsafe']} unsafe stops, {stats['num_errors']} errors")
                state.data["evaluation_s"] = since()
                state.save()

    # ------------------------------------------------------------------ extras
    def extras(self) -> None:
        """What the evaluation is read with: a learned method's frozen reference on the
        same starts and its held-out diagnostics; the videos."""
        if self.learned:
            self.matched_reference()
        if self.diagnostics:  # the branch oracle and the selector's held-out figures
            self.summary["diagnostics"] = self.diagnostics
        self.videos()

    def matched_reference(self) -> None:
        """The frozen base alone on the same starts, paired with the method per task, and
        its wall time; logged once as an MLflow run of its own."""
        state, cfg = self.state, self.cfg
        t_ref = time.perf_counter()
        ref = matched_reference(self.plan, self.wanted, self.output_dir / "datasets",
                                cfg.get("progress_bar", True), self.echo)
        self.summary["matched"] = {t: matched_start(self.journal.for_task(t),
                                                    [r for r in ref if r.task == t])
                                   for t in self.plan.tasks}
        self.timing["matched_reference_s"] = time.perf_counter() - t_ref
        if not state.data.get("matched_reference_run_id"):
            state.data["matched_reference_run_id"] = log_matched_reference(
                self.tracker, self.exp_id, self.run_name, self.parent, self.tags, cfg,
                self.plan, ref, self.run_dir)
            state.save()
        self.summary["mlflow_matched_reference"] = state.data["matched_reference_run_id"]

    def videos(self) -> None:
        """Each task's first `videos` successes and failures, replayed (once per run)."""
        state, cfg = self.state, self.cfg
        if cfg.get("videos", 0) and "videos" not in state.data:
            state.data["videos"] = record_videos(self.plan, self.journal, int(cfg["videos"]),
                                                 self.run_dir, self.tracker,
                                                 state.data["children"],
                                                 cfg.get("progress_bar", True), self.echo)
            state.save()
        if state.data.get("videos"):
            self.summary["videos"] = state.data["videos"]

    # ------------------------------------------------------------------ finish
    def finish(self) -> Path:
        """summary.json, the parent run finished with its metrics, the tables."""
        summary, state, echo = self.summary, self.state, self.echo
        summary_path = self.run_dir / "summary.json"
        summary_path.write_text(json.dumps(summary, indent=2, sort_keys=True))
        self.tracker.finish_parent(self.parent, parent_metrics(summary), summary_path)
        state.data["status"] = "finished"
        state.save()
        waiting = self.tracker.unsynced()
        if waiting:  # the journal has everything; MLflow gets the rest from harness sync
            summary["mlflow"]["unsynced"] = waiting
            summary_path.write_text(json.dumps(summary, indent=2, sort_keys=True))
            echo(f"MLflow at {self.tracker.uri} stopped answering: {waiting} writes wait in "
                 f"{self.run_dir / OUTBOX}; send them with\n  harness sync {self.run_dir}")
        echo(run_tables(summary))
        echo(f"summary: {summary_path}")
        if self.cfg.get("publish"):
            title = f"{summary['method']} on {summary['suite']} ({summary['sim']})"
            echo(f"published: {publish(self.cfg['publish'], title, run_doc(summary))}")
        return summary_path


def run_tags(cfg: dict[str, Any], plan: Plan) -> dict[str, str]:
    """The tags of a run's MLflow runs: what it ran, where, under which protocol."""
    tags = {"suite": plan.suite.name, "method": cfg["method"]["name"],
            "sim": cfg["sim"]["name"], "base": plan.worker.base, "variant": str(cfg["variant"]),
            "seed": str(cfg["seed"]), "train_seed": str(training_seed(cfg)),
            "protocol": cfg["protocol"]["name"],
            "realism": plan.worker.realism.get("name", "nominal")}
    if cfg.get("benchmark"):  # the `harness benchmark` this run belongs to
        tags["benchmark"] = str(cfg["benchmark"])
    if plan.shard:
        tags["shard"] = f"{plan.shard[0]}/{plan.shard[1]}"
    if plan.worker.base_config.get("model"):  # a learned base: which models
        tags["base_model"] = str(plan.worker.base_config["model"])
    fingerprint = numerics_fingerprint()  # compare reads it to say whether bits can match
    tags["numerics_id"] = numerics_id(fingerprint)
    tags["numerics"] = json.dumps(fingerprint, sort_keys=True)
    return tags


def run(cfg: dict[str, Any], echo=say) -> Path:
    """Run (or resume) a suite, every phase; return the path of summary.json."""
    return Run(cfg, echo).execute()
