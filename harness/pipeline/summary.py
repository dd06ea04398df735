"""A run's summary.json: what it ran, per task its statistics and MLflow run, the totals,
and the Markdown a published page shows of it."""

from __future__ import annotations

from typing import Any

from analysis.stats import summarise
from analysis.tables import format_matched_table, format_oracle_table, format_run_table
from harness.pipeline.method_training import training_seed
from harness.pipeline.plan import Plan
from harness.pipeline.state import RunState
from harness.runtime.records.journal import Journal
from harness.runtime.records.numerics import numerics_fingerprint
from harness.runtime.records.tracking import git_commit


def summary_of(plan: Plan, cfg: dict, run_name: str, tasks: dict[str, dict]) -> dict:
    """A run's summary from its per-task statistics (analysis.stats.summarise): what it ran
    and the totals over its tasks."""
    n = sum(s["episodes"] for s in tasks.values())
    return {
        "run_name": run_name,
        "suite": plan.suite.name, "method": cfg["method"]["name"], "sim": cfg["sim"]["name"],
        "variant": cfg["variant"], "seed": cfg["seed"], "protocol": cfg["protocol"]["name"],
        # the seed the method trained under (the run seed unless train_seed says otherwise)
        "train_seed": training_seed(cfg),
        "commit": git_commit(),  # what made it: a report refuses to join runs of several
        # the frozen base, and for a learned one the models it stood on (per task: its run)
        "base": plan.worker.base,
        **({"base_model": plan.worker.base_config["model"],
            "base_method": next((r["method"] for r in
                                 plan.worker.base_config.get("resolved", {}).values()), None),
            "base_runs": {t: r["run_id"] for t, r in
                          plan.worker.base_config.get("resolved", {}).items()}}
           if plan.worker.base_config.get("model") else {}),
        "episodes_per_task": plan.episodes,
        # what decides the last bits (harness.runtime.records.numerics): runs of different
        # numerics cannot be identical episode for episode
        "numerics": numerics_fingerprint(),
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


def parent_metrics(summary: dict[str, Any]) -> dict[str, float]:
    """The parent MLflow run's metrics: success per task and overall, unsafe rate, errors,
    the paired figures against the matched reference and each phase's wall time."""
    metrics = {f"eval/{t}/success_rate": s["success_rate"] for t, s in summary["tasks"].items()}
    metrics["eval/mean_success_rate"] = summary["mean_success_rate"]
    metrics["eval/unsafe_rate"] = summary["unsafe_rate"]
    metrics["eval/num_errors"] = summary["num_errors"]
    for t, paired in summary.get("matched", {}).items():
        metrics.update({f"eval/{t}/{k}": v for k, v in paired.items() if v is not None})
    metrics.update({f"time/{k}": v for k, v in summary.get("timing", {}).items()})
    return metrics


def run_tables(summary: dict[str, Any]) -> str:
    """The tables a finished run prints."""
    table = format_run_table(summary)
    if "matched" in summary:  # a learned method: against the base alone, on the same starts
        table += "\n\n" + format_matched_table(summary)
    if "diagnostics" in summary:
        table += "\n\nHeld-out branch groups (training seeds):\n" + format_oracle_table(summary)
    return table
