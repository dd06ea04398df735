"""`harness run`: main -> all tasks -> one task -> one rollout.

    validate the config (nothing is written before it passes)
    -> run folder + run.json (config, MLflow ids) -> parent MLflow run
    -> episodes through an executor, each journaled the moment it finishes
    -> a child MLflow run per task as soon as its episodes are all in
    -> summary.json (+ a printed table), parent run finished.

A killed run resumes from its journal (`resume=<run name>`): finished episodes are never
re-run or duplicated, so the final numbers equal an uninterrupted run's.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections import Counter
from dataclasses import asdict, replace
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from harness.commands.plan import ConfigError, Plan, name_variant, plan_run
from harness.commands.publish import publish
from harness.kernel.catalog import METHODS
from harness.kernel.types import EpisodeRecord
from harness.runtime.fingerprint import rollout_code_fingerprint
from harness.runtime.jobs import EpisodeJob
from harness.runtime.journal import Journal
from harness.runtime.method import TrainContext
from harness.runtime.outbox import OUTBOX, pending
from harness.runtime.progress import Progress, job_label, say, tracked
from harness.runtime.tracking import Tracker, resolve_tracking_uri
from harness.runtime.video import VideoJob, choose
from harness.runtime.worker import WorkerSpec
from results.compare import same_episode
from results.stats import matched_start, summarise
from results.tables import format_matched_table, format_oracle_table, format_run_table


def default_run_name(cfg: dict[str, Any], shard: tuple[int, int] | None = None) -> str:
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S")
    return (f"{cfg['suite']['name']}__{cfg['method']['name']}__{cfg['variant']}__"
            f"{cfg['sim']['name']}__{cfg['seed']}__{stamp}"
            + (f"__shard{shard[0]}of{shard[1]}" if shard else ""))


class RunState:
    """run.json: the resolved config and the MLflow ids, rewritten atomically."""

    def __init__(self, path: Path, data: dict[str, Any]) -> None:
        self.path, self.data = path, data

    @staticmethod
    def create(path: Path, cfg: dict[str, Any], run_name: str) -> "RunState":
        if path.exists():
            raise ConfigError(f"run {run_name!r} already exists at {path.parent}; "
                              f"continue it with resume={run_name}")
        state = RunState(path, {"run_name": run_name, "config": cfg, "status": "running",
                                "parent_run_id": None, "children": {}})
        state.save()
        return state

    @staticmethod
    def load(path: Path) -> "RunState":
        return RunState(path, json.loads(path.read_text()))

    def save(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_suffix(".tmp")
        tmp.write_text(json.dumps(self.data, indent=2, sort_keys=True))
        os.replace(tmp, self.path)


def resolve_resume(output_dir: Path, resume: str) -> Path:
    candidates = [Path(resume), output_dir / resume]
    for c in candidates:
        if (c / "run.json").is_file():
            return c
    known = sorted(p.parent.name for p in output_dir.glob("*/run.json"))
    raise ConfigError(f"resume={resume!r}: no run.json there; runs under {output_dir}: "
                      f"{', '.join(known) or 'none'}")


def run(cfg: dict[str, Any], echo=say) -> Path:
    """Run (or resume) a suite; return the path of summary.json."""
    output_dir = Path(cfg["output_dir"])
    if cfg.get("resume"):
        run_dir = resolve_resume(output_dir, str(cfg["resume"]))
        state = RunState.load(run_dir / "run.json")
        saved = state.data["config"]
        saved["executor"] = cfg["executor"]  # how to run may change; what to run may not
        saved["progress_bar"] = cfg.get("progress_bar", True)
        saved["publish"] = cfg.get("publish")
        cfg = saved
        plan = plan_run(cfg)
    else:
        plan = plan_run(cfg)
        name_variant(cfg)
        name = cfg.get("run_name") or default_run_name(cfg, plan.shard)
        run_dir = output_dir / name
        state = RunState.create(run_dir / "run.json", cfg, name)
    run_name = state.data["run_name"]

    if str(state.data.get("parent_run_id") or "").startswith("offline-") and \
            pending(run_dir / OUTBOX):
        raise ConfigError(f"run {run_name} has MLflow writes waiting from when its tracking "
                          f"server was down: send them first with harness sync {run_dir}")
    tracker = Tracker(resolve_tracking_uri(cfg["tracking"].get("uri"), output_dir), output_dir,
                      run_dir / OUTBOX)
    exp_id = tracker.experiment(plan.suite.name)
    tags = {"suite": plan.suite.name, "method": cfg["method"]["name"], "sim": cfg["sim"]["name"],
            "base": plan.worker.base, "variant": str(cfg["variant"]), "seed": str(cfg["seed"]),
            "protocol": cfg["protocol"]["name"],
            "realism": plan.worker.realism.get("name", "nominal")}
    if plan.shard:
        tags["shard"] = f"{plan.shard[0]}/{plan.shard[1]}"
    if not state.data["parent_run_id"]:
        state.data["parent_run_id"] = tracker.start_parent(exp_id, run_name, cfg, tags)
        state.save()
    parent = state.data["parent_run_id"]

    timing: dict[str, float] = {}
    diagnostics: dict[str, dict] = {}
    if METHODS.get(plan.worker.method).trains:
        plan, timing, diagnostics = train_method(plan, cfg, run_dir, output_dir, tracker,
                                                 parent, echo)

    journal = Journal(run_dir / "journal.jsonl")
    wanted = plan.episode_jobs(cfg["seed"])
    expected = Counter(e.task for e in wanted)  # per task (a shard has a share of each)
    plan = replace(plan, tasks=tuple(t for t in plan.tasks if expected[t]))
    todo = [e for e in wanted if not journal.done((e.task, e.index))]
    if len(todo) < len(wanted):
        echo(f"resuming {run_name}: {len(wanted) - len(todo)} of {len(wanted)} episodes "
             f"already journaled")

    # A resumed run's evaluation time is its sessions' sum: each session saves its own
    # with every finished task (a killed session's unfinished task is not counted).
    earlier_s = float(state.data.get("evaluation_s", 0.0))

    def log_finished_tasks() -> None:
        for t in plan.tasks:
            recs = journal.for_task(t)
            if len(recs) == expected[t] and t not in state.data["children"]:
                stats = summarise(recs)
                state.data["children"][t] = tracker.log_task(exp_id, parent, run_name, t,
                                                             stats, recs, tags, cfg)
                bar.write(f"{t}: {stats['successes']}/{stats['episodes']} successes, "
                          f"{stats['unsafe']} unsafe stops, {stats['num_errors']} errors")
                state.data["evaluation_s"] = earlier_s + time.perf_counter() - t0
                state.save()

    def per_task() -> str:  # each task's count, for the progress line in a log
        return ", ".join(f"{t} {len(journal.for_task(t))}/{expected[t]}" for t in plan.tasks)

    t0 = time.perf_counter()
    bar = Progress(f"evaluating {plan.worker.method}", len(wanted), len(wanted) - len(todo),
                   bar=cfg.get("progress_bar", True), echo=echo, detail=per_task)
    try:
        log_finished_tasks()
        for rec in plan.execute(plan.worker, todo):
            journal.append(rec)
            bar.update(1)
            if rec.error:
                bar.write(f"episode {rec.task}#{rec.index} raised: {rec.error.splitlines()[0]}")
            log_finished_tasks()
    except KeyboardInterrupt:
        bar.close()
        journal.close()
        echo(f"interrupted: {len(journal.records)} episodes are journaled; continue with\n"
             f"  harness run resume={run_name} output_dir={output_dir}")
        raise
    bar.close()
    wall = time.perf_counter() - t0
    journal.close()

    summary = build_summary(plan, cfg, state, journal, tracker.uri, wall)
    state.data["evaluation_s"] = earlier_s + wall
    state.save()
    learned = bool(timing)
    timing["evaluation_s"] = state.data["evaluation_s"]
    summary["timing"] = timing
    if learned:  # a learned method: the paired reference cohort, and its wall time
        t_ref = time.perf_counter()
        ref = matched_reference(plan, wanted, output_dir / "datasets",
                                cfg.get("progress_bar", True), echo)
        summary["matched"] = {t: matched_start(journal.for_task(t),
                                               [r for r in ref if r.task == t])
                              for t in plan.tasks}
        timing["matched_reference_s"] = time.perf_counter() - t_ref
        if not state.data.get("matched_reference_run_id"):
            state.data["matched_reference_run_id"] = log_matched_reference(
                tracker, exp_id, run_name, parent, tags, cfg, plan, ref, run_dir)
            state.save()
        summary["mlflow_matched_reference"] = state.data["matched_reference_run_id"]
    if diagnostics:  # the branch oracle and the selector's held-out diagnostics, per task
        summary["diagnostics"] = diagnostics
    if cfg.get("videos", 0) and "videos" not in state.data:
        state.data["videos"] = record_videos(plan, journal, int(cfg["videos"]), run_dir,
                                             tracker, state.data["children"],
                                             cfg.get("progress_bar", True), echo)
        state.save()
    if state.data.get("videos"):
        summary["videos"] = state.data["videos"]
    summary_path = run_dir / "summary.json"
    summary_path.write_text(json.dumps(summary, indent=2, sort_keys=True))
    parent_metrics = {f"eval/{t}/success_rate": s["success_rate"]
                      for t, s in summary["tasks"].items()}
    parent_metrics["eval/mean_success_rate"] = summary["mean_success_rate"]
    parent_metrics["eval/unsafe_rate"] = summary["unsafe_rate"]
    parent_metrics["eval/num_errors"] = summary["num_errors"]
    for t, paired in summary.get("matched", {}).items():
        parent_metrics.update({f"eval/{t}/{k}": v for k, v in paired.items() if v is not None})
    parent_metrics.update({f"time/{k}": v for k, v in summary.get("timing", {}).items()})
    tracker.finish_parent(parent, parent_metrics, summary_path)
    state.data["status"] = "finished"
    state.save()
    waiting = tracker.unsynced()
    if waiting:  # the journal has everything; MLflow gets the rest from harness sync
        summary["mlflow"]["unsynced"] = waiting
        summary_path.write_text(json.dumps(summary, indent=2, sort_keys=True))
        echo(f"MLflow at {tracker.uri} stopped answering: {waiting} writes wait in "
             f"{run_dir / OUTBOX}; send them with\n  harness sync {run_dir}")
    table = format_run_table(summary)
    if "matched" in summary:  # a learned method: against the base alone, on the same starts
        table += "\n\n" + format_matched_table(summary)
    if "diagnostics" in summary:
        table += "\n\nHeld-out branch groups (training seeds):\n" + format_oracle_table(summary)
    echo(table)
    echo(f"summary: {summary_path}")
    if cfg.get("publish"):
        title = f"{summary['method']} on {summary['suite']} ({summary['sim']})"
        echo(f"published: {publish(cfg['publish'], title, run_doc(summary))}")
    return summary_path


def run_doc(summary: dict) -> str:
    """The run's tables in Markdown, with the wall time of each phase."""
    parts = ["```", format_run_table(summary), "```"]
    if "matched" in summary:
        parts += ["", format_matched_table(summary)]
    if "diagnostics" in summary:
        parts += ["", "Held-out branch groups (training seeds; the oracle is the best of "
                  "the group's branches):", "", format_oracle_table(summary)]
    timing = summary.get("timing")
    if timing:
        parts += ["", "Wall time on this machine: " + ", ".join(
            f"{k.removesuffix('_s').replace('_', ' ')} {v:.0f} s" for k, v in timing.items())
            + "."]
    return "\n".join(parts)


def _tracked_jobs(plan: Plan, spec: WorkerSpec, jobs: list, bar: bool, echo):
    """A method's training jobs on the run's executor, with their progress in the log."""
    return tracked(plan.execute(spec, jobs),
                   f"training {plan.worker.method}: {job_label(jobs)}", len(jobs), "jobs",
                   bar=bar, echo=echo)


def train_method(plan: Plan, cfg: dict, run_dir: Path, output_dir: Path, tracker: Tracker,
                 parent: str, echo) -> tuple[Plan, dict[str, float], dict[str, dict]]:
    """Train a learning method on training seeds before the protocol; the models it makes
    go to every evaluation worker through its config. A resumed run reuses them."""
    done = run_dir / "train" / "report.json"
    if done.exists():
        report = json.loads(done.read_text())
        echo(f"reusing the trained {plan.worker.method} in {done.parent}")
    else:
        method = METHODS.get(plan.worker.method)(**plan.worker.method_config)
        rollouts = replace(plan.worker, method=None, method_config={})  # base and sim only
        bar = cfg.get("progress_bar", True)
        ctx = TrainContext(
            sim=plan.worker.sim, engine=plan.worker.engine, control_hz=plan.worker.control_hz,
            rollout=plan.worker.rollout, tasks=plan.tasks, seed=int(cfg["seed"]),
            work_dir=run_dir / "train", cache_dir=output_dir / "datasets",
            run=lambda jobs: _tracked_jobs(plan, rollouts, list(jobs), bar, echo),
            base=plan.worker.base, base_config=plan.worker.base_config,
            realism=plan.worker.realism,
            log_metrics=lambda m, step=None: tracker.log_metrics(parent, m, step),
            log_curve=lambda name, values: tracker.log_curve(parent, name, values),
            log_artifact=lambda p, where=None: tracker.log_path(parent, p, where),
            log_dataset=lambda p, name, digest: tracker.log_dataset(parent, p, name, digest))
        echo(f"training {plan.worker.method} on training seeds ({', '.join(plan.tasks)})")
        updates = method.learn(ctx)
        report = {"updates": updates, "report": getattr(method, "report", {})}
        done.parent.mkdir(parents=True, exist_ok=True)
        done.write_text(json.dumps(report, indent=2, default=float))
        tracker.client.log_artifact(parent, str(done))
    config = {**plan.worker.method_config, **report["updates"]}
    timing = dict(report["report"].get("timing", {}))
    diagnostics = {t: r["held_out"] for t, r in report["report"].items()
                   if isinstance(r, dict) and "held_out" in r}
    return replace(plan, worker=replace(plan.worker, method_config=config)), timing, diagnostics


def record_videos(plan: Plan, journal: Journal, per_outcome: int, run_dir: Path,
                  tracker: Tracker, children: dict[str, str], bar: bool, echo) -> dict:
    """MP4s (and tactile strips) of each task's first successes and failures, replayed from
    their seeds, saved under videos/ and logged to the task's MLflow run. A replay that does
    not reproduce its evaluated episode is kept but named as such."""
    picked = {t: choose(journal.for_task(t), per_outcome) for t in plan.tasks}
    fps = plan.worker.realism.get("control_hz") or plan.worker.control_hz  # one frame/decision
    jobs = [VideoJob(r.task, r.index, r.seed, fps=fps)
            for recs in picked.values() for r in recs]
    done: dict[str, list[dict]] = {t: [] for t in plan.tasks}
    evaluated = {(r.task, r.index): r for recs in picked.values() for r in recs}
    for out in tracked(plan.execute(plan.worker, jobs),
                       "recording episode videos", len(jobs), "ep", bar=bar, echo=echo):
        rec = out["record"]
        original = evaluated[(rec.task, rec.index)]
        outcome = "success" if original.success else "failure"
        stem = run_dir / "videos" / rec.task / f"{rec.index:04d}_{outcome}"
        stem.parent.mkdir(parents=True, exist_ok=True)
        files = []
        for suffix, data in ((".mp4", out["mp4"]), ("_tactile.png", out["strip"])):
            if data:
                path = stem.parent / (stem.name + suffix)
                path.write_bytes(data)
                files.append(path)
                if rec.task in children:
                    tracker.log_path(children[rec.task], path, "videos")
        same = same_episode(rec, original)
        if not same:
            echo(f"video of {rec.task}#{rec.index}: the replay differs from the evaluated "
                 f"episode ({rec.stop_reason} vs {original.stop_reason})")
        done[rec.task].append({"index": rec.index, "outcome": outcome, "replay_identical": same,
                               "files": [str(p.relative_to(run_dir)) for p in files]})
    return {t: sorted(v, key=lambda d: d["index"]) for t, v in done.items()}


def matched_reference(plan: Plan, wanted: list[EpisodeJob], cache_dir: Path, bar: bool,
                      echo) -> list[EpisodeRecord]:
    """The frozen base alone (`method=reference`) on the very same starts, for the paired
    comparison (difference, Rec, Pres). Its episodes are cached by (simulator settings,
    base, starts, rollout code): ablations share them."""
    spec = replace(plan.worker, method="reference", method_config={})
    key = hashlib.sha1(json.dumps([asdict(spec), [asdict(e) for e in wanted],
                                   rollout_code_fingerprint()],
                                  sort_keys=True).encode()).hexdigest()[:12]
    path = cache_dir / f"reference_episodes_{key}.json"
    if path.exists():
        return [EpisodeRecord.from_dict(d) for d in json.loads(path.read_text())]
    echo("running the frozen reference on the same starts (matched-start comparison)")
    ref = list(tracked(plan.execute(spec, wanted),
                       "the reference on the same starts", len(wanted), "ep",
                       bar=bar, echo=echo))
    cache_dir.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps([r.to_dict() for r in ref]))
    return ref


def log_matched_reference(tracker: Tracker, exp_id: str, run_name: str, parent: str,
                          tags: dict[str, str], cfg: dict, plan: Plan,
                          ref: list[EpisodeRecord], run_dir: Path) -> str:
    """The matched reference cohort as an MLflow run of its own (tagged method=reference,
    role=matched_reference, matched_to=<the method's run>), with a child per task like any
    run, so the UI shows the two side by side."""
    name = f"{run_name}__matched_reference"
    ref_tags = {**tags, "method": "reference", "variant": "default",
                "role": "matched_reference", "matched_to": parent}
    ref_cfg = {**cfg, "method": {"name": "reference"}, "variant": "default"}
    rid = tracker.start_parent(exp_id, name, ref_cfg, ref_tags)
    stats = {}
    for t in plan.tasks:
        recs = sorted((r for r in ref if r.task == t), key=lambda r: r.index)
        stats[t] = summarise(recs)
        stats[t]["mlflow_run_id"] = tracker.log_task(exp_id, rid, name, t, stats[t], recs,
                                                     ref_tags, ref_cfg)
    summary = {**summary_of(plan, ref_cfg, name, stats), "matched_to": run_name}
    # a summary.json like any run's (harness report reads it), in a folder of its own
    path = run_dir / "matched_reference" / "summary.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(summary, indent=2, sort_keys=True))
    metrics = {f"eval/{t}/success_rate": st["success_rate"] for t, st in stats.items()}
    metrics["eval/mean_success_rate"] = summary["mean_success_rate"]
    metrics["eval/unsafe_rate"] = summary["unsafe_rate"]
    tracker.finish_parent(rid, metrics, path)
    tracker.client.set_tag(parent, "matched_reference_run", rid)
    return rid


def summary_of(plan: Plan, cfg: dict, run_name: str, tasks: dict[str, dict]) -> dict:
    """A run's summary from its per-task statistics (results.stats.summarise): what it ran
    and the totals over its tasks."""
    n = sum(s["episodes"] for s in tasks.values())
    return {
        "run_name": run_name,
        "suite": plan.suite.name, "method": cfg["method"]["name"], "sim": cfg["sim"]["name"],
        "variant": cfg["variant"], "seed": cfg["seed"], "protocol": cfg["protocol"]["name"],
        "episodes_per_task": plan.episodes,
        "tasks": tasks,
        "mean_success_rate": sum(s["success_rate"] for s in tasks.values()) / len(tasks),
        "unsafe_rate": sum(s["unsafe"] for s in tasks.values()) / n if n else 0.0,
        "num_errors": sum(s["num_errors"] for s in tasks.values()),
    }


def build_summary(plan: Plan, cfg: dict, state: RunState, journal: Journal, uri: str,
                  wall_seconds: float) -> dict:
    tasks = {}
    for t in plan.tasks:
        stats = summarise(journal.for_task(t))
        stats["mlflow_run_id"] = state.data["children"].get(t)
        tasks[t] = stats
    return {**summary_of(plan, cfg, state.data["run_name"], tasks),
            "mlflow": {"tracking_uri": uri, "parent_run_id": state.data["parent_run_id"]},
            "wall_seconds_this_session": wall_seconds,
            **({"shard": cfg["shard"]} if cfg.get("shard") else {})}
