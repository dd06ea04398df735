"""Where an episode's time goes: cProfile over whole episodes (resets included) in one
worker, the way a run's worker runs them. One command, prints the figures:

    python -m benchmarks.profile                                   # reference, pybullet
    python -m benchmarks.profile --task insert_tube --episodes 12 --top 20
    python -m benchmarks.profile --vitar-run runs/<a vitar run folder>   # and ViTaR's

For each method: steps per second over the episodes, the engine's step as a share of the
time, and the functions with the most time of their own. The episodes are the evaluation
starts of run seed 0 (a profile judges nothing, it only times); the first one warms up
the worker and is not counted.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import time
from pathlib import Path

from benchmarks.vitar_model import vitar_spec
from harness.runtime.episode.protocol import eval_seed
from harness.runtime.execution.jobs import EpisodeJob
from harness.runtime.execution.worker import Worker, WorkerSpec

ENGINE_STEP = {"pybullet": "stepSimulation", "robosuite": "mj_step", "maniskill": "step"}


def profile(spec: WorkerSpec, jobs: list[EpisodeJob], top: int) -> tuple[str, dict]:
    worker = Worker(spec)
    try:
        worker(jobs[0])  # builds what is built once per worker
        prof, steps = cProfile.Profile(), 0
        t0 = time.perf_counter()
        prof.enable()
        for job in jobs[1:]:
            steps += worker(job).steps
        prof.disable()
        seconds = time.perf_counter() - t0
    finally:
        worker.close()
    stats = pstats.Stats(prof)
    engine = sum(v[2] for k, v in stats.stats.items()  # type: ignore[attr-defined]
                 if ENGINE_STEP.get(spec.sim, "step") in k[2])
    text = io.StringIO()
    pstats.Stats(prof, stream=text).sort_stats("tottime").print_stats(top)
    lines = [line for line in text.getvalue().splitlines()
             if line.strip() and not line.lstrip().startswith(("Ordered by", "List reduced"))]
    return "\n".join(lines), {"episodes": len(jobs) - 1, "steps": steps, "seconds": seconds,
                              "steps_per_s": steps / seconds, "engine_share": engine / seconds}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sim", default="pybullet")
    ap.add_argument("--task", default="insert_tube")
    ap.add_argument("--episodes", type=int, default=8)
    ap.add_argument("--top", type=int, default=15)
    ap.add_argument("--vitar-run", help="a finished vitar run folder: profile its models too")
    args = ap.parse_args()
    jobs = [EpisodeJob(args.task, i, eval_seed(0, i)) for i in range(args.episodes + 1)]
    specs = {"reference": WorkerSpec(sim=args.sim, method="reference")}
    if args.vitar_run:
        specs["vitar"] = vitar_spec(Path(args.vitar_run), args.sim)
    for name, spec in specs.items():
        text, figures = profile(spec, jobs, args.top)
        print(f"=== {name} on {args.task} ({args.sim}): {figures['episodes']} episodes, "
              f"{figures['steps']} steps in {figures['seconds']:.2f} s = "
              f"{figures['steps_per_s']:.1f} steps/s; the engine's step "
              f"{figures['engine_share']:.0%} of it")
        print(text)


if __name__ == "__main__":
    main()
