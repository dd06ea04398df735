"""Evidence that a learned baseline learned: trained against its own untrained
initialisation, on held-out *training* seeds (never the evaluation cohort). One command,
prints the figures:

    python -m benchmarks.learning                              # act and tactile_vla, lift_can
    python -m benchmarks.learning --methods act --tasks lift_can insert_tube --episodes 30
    python -m benchmarks.learning --publish docs/results/learning.md
    python -m benchmarks.learning --curve 500 1000 3000 --methods act --tasks ...   # steps

With --curve, each method is trained at each listed number of gradient steps (the same
seed: a shorter run is the longer one's prefix, there is no schedule) and every trained
policy is scored on the same held-out training seeds: the learning curve that sets a
method's `steps`, never read from the evaluation cohort. `--trained STEPS=DIR` reuses a
finished run's models (its train/ folder) for one point of the curve instead of training.

Per method and task: the training loss's first and last point, and the success of the
trained policy and of the initialisation (`untrained`: the method's settings with no
training steps) over the same episodes.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from harness.commandline.publish import publish
from harness.kernel.catalog import METHODS
from harness.runtime.episode.method_api import TrainContext
from harness.runtime.episode.protocol import train_seed
from harness.runtime.execution import executors
from harness.runtime.execution.jobs import EpisodeJob
from harness.runtime.execution.worker import WorkerSpec

HELD_OUT = 7000  # training seeds from here on are used by no method's training
UNTRAINED = {"act": {"steps": 0}, "tactile_vla": {"steps": 0}}


def learn(method: str, settings: dict[str, Any], tasks: tuple[str, ...], sim: str,
          where: Path, workers: int) -> tuple[dict[str, Any], dict[str, Any], float]:
    cls = METHODS.get(method)
    m = cls(**settings)
    rollouts = WorkerSpec(sim=sim, method=None)
    ctx = TrainContext(sim=sim, engine={}, control_hz=20.0, rollout={}, tasks=tasks, seed=0,
                       work_dir=where / method / json.dumps(settings, sort_keys=True),
                       cache_dir=where / "datasets",
                       run=lambda jobs: executors.run("processes", rollouts, jobs, workers))
    t0 = time.perf_counter()
    updates = m.learn(ctx)
    return {**settings, **updates}, getattr(m, "report", {}), time.perf_counter() - t0


def success(method: str, config: dict[str, Any], task: str, sim: str, episodes: int,
            workers: int) -> float:
    spec = WorkerSpec(sim=sim, method=method, method_config=config)
    jobs = [EpisodeJob(task, i, train_seed(0, HELD_OUT + i)) for i in range(episodes)]
    return float(np.mean([r.success for r in executors.run("processes", spec, jobs, workers)]))


def curve(args, where: Path) -> str:
    """Success per task against gradient steps, every method on the same held-out starts."""
    reuse = dict(item.split("=", 1) for item in args.trained)
    rows = ["| method | steps | " + " | ".join(args.tasks) + " | pooled | training s |",
            "|---|---|" + "---|" * (len(args.tasks) + 2)]
    for method in args.methods:
        settings = dict(kv.split("=", 1) for kv in args.settings)
        settings = {k: json.loads(v) for k, v in settings.items()}
        for steps in args.curve:
            if f"{method}:{steps}" in reuse:
                config, seconds = {**settings, "steps": steps,
                                   "model_dir": reuse[f"{method}:{steps}"]}, float("nan")
            else:
                config, _, seconds = learn(method, {**settings, "steps": steps},
                                           tuple(args.tasks), args.sim, where, args.workers)
            rates = [success(method, config, t, args.sim, args.episodes, args.workers)
                     for t in args.tasks]
            label = method + "".join(f" {k}={v}" for k, v in settings.items())
            rows.append(f"| {label} | {steps} | " + " | ".join(f"{r:.2f}" for r in rates)
                        + f" | {np.mean(rates):.3f} | {seconds:.0f} |")
            print(rows[-1], flush=True)
    return "\n".join(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--methods", nargs="+", default=["act", "tactile_vla"])
    ap.add_argument("--tasks", nargs="+", default=["lift_can"])
    ap.add_argument("--sim", default="pybullet")
    ap.add_argument("--episodes", type=int, default=30)
    ap.add_argument("--workers", type=int, default=executors.default_workers())
    ap.add_argument("--cache", default=None, help="a folder kept between calls (demos)")
    ap.add_argument("--publish", default=None)
    ap.add_argument("--curve", nargs="+", type=int, default=None,
                    help="gradient steps: the learning curve of each method's `steps`")
    ap.add_argument("--settings", nargs="*", default=[],
                    help="method settings for the curve, KEY=JSON (tactile=true)")
    ap.add_argument("--trained", nargs="*", default=[],
                    help="METHOD:STEPS=DIR: a finished run's models for one point")
    args = ap.parse_args()
    where = Path(args.cache or tempfile.mkdtemp(prefix="learning_"))
    if args.curve:
        table = curve(args, where)
        print(table)
        if args.publish:
            notes = (f"{args.sim}, {args.episodes} episodes per task on training seeds "
                     f"train_seed(0, {HELD_OUT}...) that no training uses, the same for every "
                     "row. Training s covers all the listed tasks (nan: a finished run's "
                     "models, reused).")
            print(f"published: {publish(args.publish, 'Learning curve', table, notes)}")
        return
    rows = ["| method | task | loss first -> last | untrained | trained | training s |",
            "|---|---|---|---|---|---|"]
    for method in args.methods:
        trained, report, seconds = learn(method, {}, tuple(args.tasks), args.sim, where,
                                         args.workers)
        untrained, _, _ = learn(method, UNTRAINED[method], tuple(args.tasks), args.sim,
                                where, args.workers)
        for task in args.tasks:
            r = report.get(task, {})
            a = success(method, untrained, task, args.sim, args.episodes, args.workers)
            b = success(method, trained, task, args.sim, args.episodes, args.workers)
            loss = " -> ".join(f"{r[k]:.3f}" for k in ("first_loss", "last_loss")
                               if r.get(k) is not None) or "-"
            rows.append(f"| {method} | {task} | {loss} | {a:.2f} | {b:.2f} | {seconds:.0f} |")
            print(rows[-1], flush=True)
    table = "\n".join(rows)
    print(table)
    if args.publish:
        notes = (f"{args.sim}, {args.episodes} episodes per cell on training seeds "
                 f"train_seed(0, {HELD_OUT}...) that no training uses; `untrained` is each "
                 "method's initialisation (its settings with no training steps). Training s "
                 "covers all the listed tasks, demonstrations included the first time.")
        print(f"published: {publish(args.publish, 'Learning evidence', table, notes)}")


if __name__ == "__main__":
    main()
