"""A benchmark's report, from its finished run folders (harness.pipeline.benchmark).

Per simulator: success per task (mean over seeds, min-max), the IQM over task x seed with
its stratified bootstrap interval, ViTaR against each method (the probability of
improvement, and the paired difference per task pooled over the seeds they share) and the
cost of training. Every row names its commit; runs of several commits (or of a dirty tree)
are refused unless allowed. Written as Markdown (stamped: harness.commandline.publish) and
as report.json beside it.
"""

from __future__ import annotations

import json
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from analysis.aggregates import (
    iqm_estimates,
    probability_of_improvement,
    resampled_rates,
    seed_spread,
)
from analysis.paired_comparison import paired_result
from harness.commandline.publish import publish
from harness.kernel.types import EpisodeRecord
from harness.pipeline.plan import ConfigError
from harness.runtime.records.journal import Journal
from harness.runtime.records.machine_load import SHARED_ABOVE

FOCUS = "vitar"  # the entry the report compares every other one with, unless told


@dataclass
class BenchRun:
    """One finished run of the benchmark: its summary and its episodes by task."""

    folder: Path
    summary: dict[str, Any]
    episodes: dict[str, list[EpisodeRecord]]
    entry: str

    @property
    def commit(self) -> str:
        return self.summary.get("commit") or "unknown"


def load_bench_run(folder: Path) -> BenchRun:
    summary = json.loads((folder / "summary.json").read_text())
    journal = Journal(folder / "journal.jsonl")
    try:
        episodes = {t: journal.for_task(t) for t in summary["tasks"]}
    finally:
        journal.close()
    entry = folder.name.split("__")[-2]  # <benchmark>__<sim>__<entry>__t<seed>
    return BenchRun(folder, summary, episodes, entry)


def check_one_commit(runs: list[BenchRun], allow_mixed: bool) -> None:
    """ConfigError unless every run comes from one clean commit (or mixing is allowed)."""
    commits = defaultdict(list)
    for r in runs:
        commits[r.commit].append(r.folder.name)
    dirty = [c for c in commits if c.endswith("-dirty") or c == "unknown"]
    if allow_mixed or (len(commits) == 1 and not dirty):
        return
    listing = "; ".join(f"{c}: {', '.join(sorted(names))}" for c, names in commits.items())
    why = "several commits" if len(commits) > 1 else "a dirty tree"
    raise ConfigError(f"these runs come from {why} ({listing}): one table must come from one "
                      f"clean commit. Re-run them at one commit, or pass allow_mixed=true "
                      f"(each row then names its commit)")


def _scores(runs: list[BenchRun], tasks: list[str]) -> dict[str, dict[str, np.ndarray]]:
    """entry -> task -> (seeds, episodes) successes, episodes in index order."""
    by_entry: dict[str, list[BenchRun]] = defaultdict(list)
    for r in runs:
        by_entry[r.entry].append(r)
    out = {}
    for entry, rs in by_entry.items():
        rs = sorted(rs, key=lambda r: r.summary.get("train_seed", 0))
        out[entry] = {t: np.array([[e.success for e in sorted(r.episodes[t],
                                                                key=lambda e: e.index)]
                                   for r in rs], dtype=float) for t in tasks}
    return out


def _paired(runs: list[BenchRun], focus: str, other: str, task: str | None):
    """ViTaR against `other` on the seeds both have, pooled: paired_result (b = focus)."""
    seeds = defaultdict(dict)
    for r in runs:
        if r.entry in (focus, other):
            seeds[r.summary.get("train_seed", 0)][r.entry] = r
    pairs = []
    for pair in seeds.values():
        if focus in pair and other in pair:
            for t in ([task] if task else pair[focus].episodes):
                theirs = {e.seed: e for e in pair[other].episodes[t]}
                pairs += [(theirs[e.seed], e) for e in pair[focus].episodes[t]
                          if e.seed in theirs]
    return paired_result(pairs) if pairs else None


def cost_row(run: BenchRun) -> dict[str, float]:
    """A run's cost; nan where it is not known (demonstrations recorded before their steps
    were counted: training_cost's sim_steps is null; the training wall time of a run resumed
    mid-training, which leaves out the jobs an earlier session trained)."""
    c = run.summary.get("training_cost", {})
    timing = run.summary.get("timing", {})
    train_wall = timing.get("collection_s", 0.0) + timing.get("training_s", 0.0)

    def count(key: str) -> float:
        value = c.get(key, 0)
        return float("nan") if value is None else float(value)

    return {"sim_steps": count("sim_steps"), "restores": count("restores"),
            "demos": count("demos"), "demo_steps": count("demo_steps"),
            "gradient_steps": count("gradient_steps"),
            "train_wall_s": float("nan") if c.get("reused_training_jobs") else train_wall,
            "eval_wall_s": timing.get("evaluation_s", 0.0)}


def sim_section(sim: str, runs: list[BenchRun], focus: str = FOCUS
                ) -> tuple[list[str], dict[str, Any]]:
    tasks = list(runs[0].summary["tasks"])
    order = list(dict.fromkeys(r.entry for r in runs))
    scores = _scores(runs, tasks)
    boot = resampled_rates(scores)  # one set of resamples for the IQMs and P(improvement)
    iqm = iqm_estimates(scores, boot=boot)
    seeds = {e: scores[e][tasks[0]].shape[0] for e in order}
    commits = {e: sorted({r.commit[:10] for r in runs if r.entry == e}) for e in order}
    lines = [f"## {sim}: success per task", "",
             f"Mean over training seeds (min-max), {runs[0].summary['episodes_per_task']} "
             f"episodes per task and seed, every run on run seed "
             f"{runs[0].summary['seed']}'s starts. IQM: interquartile mean over task x seed, "
             "95% stratified bootstrap interval (analysis/aggregates.py).", "",
             "| entry | seeds | " + " | ".join(tasks) + " | mean | IQM [95%] | commit |",
             "|---|---|" + "---|" * (len(tasks) + 3)]
    data: dict[str, Any] = {"tasks": tasks, "entries": {}}
    for e in order:
        per_task = {t: seed_spread(scores[e][t]) for t in tasks}
        cells = [f"{mean:.2f}" + (f" ({lo:.2f}-{hi:.2f})" if seeds[e] > 1 else "")
                 for mean, lo, hi in per_task.values()]
        mean = float(np.mean([scores[e][t].mean() for t in tasks]))
        lines.append(f"| {e} | {seeds[e]} | " + " | ".join(cells) + f" | {mean:.3f} | "
                     f"{iqm[e].text()} | {', '.join(commits[e])} |")
        data["entries"][e] = {"seeds": seeds[e], "mean": mean, "iqm": iqm[e].__dict__,
                              "per_task": per_task,
                              "commits": commits[e],
                              "runs": [r.folder.name for r in runs if r.entry == e]}
    if focus in scores and len(order) > 1:
        poi = probability_of_improvement(scores, focus, boot=boot)
        lines += ["", f"## {sim}: {focus} against each method", "",
                  "P(ViTaR > it): the probability that ViTaR's success on a task beats the "
                  "method's, over every pair of their seeds (ties count half), averaged over "
                  "the tasks, with its 95% stratified bootstrap interval. Paired: ViTaR minus "
                  "it over the same starts, pooled over the tasks and the seeds both have, "
                  "95% Newcombe interval, exact McNemar p.", "",
                  "| method | its IQM | ViTaR IQM - its | P(ViTaR > it) | paired, pooled | "
                  "pairs | p |", "|---|---|---|---|---|---|---|"]
        for e in order:
            if e == focus:
                continue
            p = _paired(runs, focus, e, None)
            diff = iqm[focus].value - iqm[e].value
            paired = (f"{p.difference:+.3f} [{p.ci_low:+.3f}, {p.ci_high:+.3f}]" if p
                      else "-")
            lines.append(f"| {e} | {iqm[e].text()} | {diff:+.3f} | {poi[e].text()} | "
                         f"{paired} | {p.pairs if p else 0} | "
                         f"{f'{p.p_value:.3g}' if p else '-'} |")
            data["entries"][e]["vs_vitar"] = {"poi": poi[e].__dict__,
                                              "paired": p.to_dict() if p else None}
        lines += ["", f"## {sim}: {focus} minus each method, per task", "",
                  "Paired on the same starts, pooled over the seeds both have; 95% Newcombe "
                  "interval; * where the exact McNemar p < 0.05 (not corrected for the "
                  "tasks).", "", "| method | " + " | ".join(tasks) + " |",
                  "|---|" + "---|" * len(tasks)]
        for e in order:
            if e == focus:
                continue
            cells = []
            for t in tasks:
                p = _paired(runs, focus, e, t)
                cells.append("-" if p is None else
                             f"{p.difference:+.2f} [{p.ci_low:+.2f}, {p.ci_high:+.2f}]"
                             + ("*" if p.p_value < 0.05 else ""))
            lines.append(f"| {e} | " + " | ".join(cells) + " |")
    lines += ["", f"## {sim}: the cost of training", "",
              "Per run, mean over the entry's seeds. Simulator steps: every control step "
              "simulated to train (demonstrations, ViTaR's branches and the rollouts that "
              "find its decision points, the base's rollouts for the dictionary, RL's "
              "environment steps), counted at the simulator; restores: state restores "
              "(ViTaR's branches). Wall: collection and training on this machine's 2 cores "
              "(evaluation beside it), from the seeds that had the machine to themselves; "
              "n/a where not known (a run resumed mid-training leaves out what the stopped "
              "session trained).", "",
              "| entry | simulator steps | restores | demos | demo steps | gradient steps | "
              "train wall s | eval wall s |", "|---|---|---|---|---|---|---|---|"]
    marked = False
    for e in order:
        mine = [r for r in runs if r.entry == e]
        rows = [cost_row(r) for r in mine]
        # wall times from the runs that had the machine to themselves, where there are any
        alone = [row for row, r in zip(rows, mine) if not was_shared(r)]
        m = {k: float(np.mean([row[k] for row in (alone or rows if k in WALLS else rows)]))
             for k in rows[0]}
        cells = [("n/a" if np.isnan(v) else f"{v:,.0f}")
                 + (" †" if k in WALLS and not alone else "") for k, v in m.items()]
        marked = marked or not alone
        lines.append(f"| {e} | " + " | ".join(cells) + " |")
        data["entries"][e]["cost"] = {**m, "walls_from_shared_machine": not alone}
    if marked:
        lines += ["", f"†: every run of the entry shared the machine with other work (a mean "
                  f"load above {SHARED_ABOVE} x the cores while it ran), so its wall times are "
                  "not its own. Where some of an entry's runs had the machine to themselves, "
                  "its wall times are theirs."]
    return lines, data


WALLS = ("train_wall_s", "eval_wall_s")


def was_shared(run: BenchRun) -> bool:
    """Whether the machine was shared while the run ran (its summary's machine_load; a run
    made before that was recorded counts as not shared)."""
    return bool(run.summary.get("machine_load", {}).get("shared", False))


def write_benchmark_report(name: str, commit: str, folders: list[Path], path: Path,
                           allow_mixed: bool = False, focus: str = FOCUS) -> Path:
    """The report of these finished runs, at `path` (and report.json beside it)."""
    runs = [load_bench_run(f) for f in folders]
    check_one_commit(runs, allow_mixed)
    by_sim: dict[str, list[BenchRun]] = defaultdict(list)
    for r in runs:
        by_sim[r.summary["sim"]].append(r)
    numerics = sorted({r.summary.get("numerics", {}).get("portable", "unknown") for r in runs})
    body = [f"Benchmark `{name}`: {len(runs)} runs of suite {runs[0].summary['suite']}, "
            f"made at commit `{commit}`, portable mode {', '.join(numerics)} "
            "(harness.runtime.records.numerics). Each run's folder and MLflow run are "
            "tagged `benchmark=" + name + "`.", ""]
    data: dict[str, Any] = {"benchmark": name, "commit": commit, "sims": {}}
    for sim, rs in by_sim.items():
        lines, data["sims"][sim] = sim_section(sim, rs, focus)
        body += [*lines, ""]
    path.parent.mkdir(parents=True, exist_ok=True)
    (path.parent / (path.stem + ".json")).write_text(json.dumps(data, indent=2, default=float))
    return publish(path, f"Benchmark {name}", "\n".join(body), commit=commit)
