"""Proof that a speed-up changed nothing, without a full run: fixed episodes on every
simulator written as run folders, for scripts/same_outcomes.py to compare before and after.

    python -m benchmarks.identity DIR_BEFORE                  # on the old commit
    python -m benchmarks.identity DIR_AFTER                   # on the new one
    python scripts/same_outcomes.py DIR_BEFORE DIR_AFTER      # exit 1 on a difference
    python -m benchmarks.identity DIR --sims pybullet --episodes 10 \\
        --vitar-run runs/<a vitar run>                        # ... and ViTaR's episodes

DIR gets one folder per simulator and method (`pybullet__reference/journal.jsonl`, ...).
The seeds are the benchmarks' own (in no protocol's cohort), one worker per simulator and
method, so an episode also follows every episode before it on the same worker, as in a run.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from benchmarks.speed import SEED
from benchmarks.vitar_model import trained_tasks, vitar_spec
from harness.kernel.catalog import SIMS
from harness.runtime.execution.jobs import EpisodeJob
from harness.runtime.execution.worker import Worker, WorkerSpec
from harness.runtime.records.journal import Journal
from harness.tasks import TASKS


def write(folder: Path, spec: WorkerSpec, tasks: list[str], episodes: int) -> int:
    """The episodes of `tasks` on one worker, journaled in folder/journal.jsonl."""
    worker, journal = Worker(spec), Journal(folder / "journal.jsonl")
    try:
        for task in tasks:
            for i in range(episodes):
                journal.append(worker(EpisodeJob(task, i, SEED + i)))
    finally:
        journal.close()
        worker.close()
    return len(tasks) * episodes


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dir", type=Path, help="where the run folders go (must not hold them)")
    ap.add_argument("--sims", nargs="*", default=SIMS.names())
    ap.add_argument("--episodes", type=int, default=3, help="per task")
    ap.add_argument("--vitar-run", type=Path, help="a finished vitar run: its episodes too")
    args = ap.parse_args()
    if list(args.dir.glob("*/journal.jsonl")):
        ap.error(f"{args.dir} already holds episode journals: give an empty or new folder")
    runs = {f"{sim}__reference": (WorkerSpec(sim=sim, method="reference"), TASKS.names())
            for sim in args.sims}
    if args.vitar_run is not None:
        runs["pybullet__vitar"] = (vitar_spec(args.vitar_run), trained_tasks(args.vitar_run))
    for name, (spec, tasks) in runs.items():
        n = write(args.dir / name, spec, tasks, args.episodes)
        print(f"{args.dir / name}: {n} episodes")


if __name__ == "__main__":
    main()
