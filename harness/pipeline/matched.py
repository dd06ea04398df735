"""The matched reference of a learned method's run: the frozen base alone on the very same
starts, cached (ablations share it) and logged as an MLflow run of its own beside the
method's, for the paired comparison (difference, Rec, Pres)."""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, replace
from pathlib import Path

from analysis.stats import summarise
from harness.kernel.types import EpisodeRecord
from harness.pipeline.plan import Plan
from harness.pipeline.summary import summary_of
from harness.runtime.episode.fingerprint import rollout_code_fingerprint
from harness.runtime.execution.jobs import EpisodeJob
from harness.runtime.records.progress import tracked
from harness.runtime.records.tracking import Tracker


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
