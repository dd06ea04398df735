"""The videos a run keeps: each task's first successes and failures replayed from their
seeds after the evaluation (rendering stays out of the timed episodes), checked against
the evaluated records."""

from __future__ import annotations

from pathlib import Path

from analysis.paired_comparison import same_episode
from harness.pipeline.plan import Plan
from harness.runtime.records.journal import Journal
from harness.runtime.records.progress import tracked
from harness.runtime.records.tracking import Tracker
from harness.runtime.records.video import VideoJob, choose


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
