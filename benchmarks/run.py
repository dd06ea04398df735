"""Speed benchmarks of the run path. One command, prints the figures:

    python -m benchmarks.run            # or: make bench
    python -m benchmarks.run --episodes 40 --json bench.json

1. control steps/s of the raw PyBullet adapter (a held block, contacts read every step)
   against steps/s of full episodes through the harness (reset + pre-phase, reference
   chunks, observation, clipping, safety checks, judging);
2. episodes/s through the local-process executor with 1 and 2 workers.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from threadpoolctl import threadpool_limits

from adapters.checks import grasp_block
from adapters.pybullet.adapter import PyBulletAdapter
from harness import executors
from harness.rollout import run_episode
from harness.tasks import TASKS
from harness.worker import EpisodeSpec, WorkerSpec
from methods.reference import FrozenReference


def raw_adapter_steps_per_second(steps: int) -> float:
    sim = PyBulletAdapter()
    grasp_block(sim)
    action = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.01])
    t0 = time.perf_counter()
    for k in range(steps):
        action[2] = 0.002 * (-1) ** k
        sim.step(action)
        sim.contacts("left"), sim.contacts("right")
    rate = steps / (time.perf_counter() - t0)
    sim.close()
    return rate


def harness_steps_per_second(task_name: str, episodes: int) -> tuple[float, float]:
    """Policy steps/s of whole episodes (resets included) and of the steps alone (the
    reset + pre-phase time, measured separately on the same seeds, taken out)."""
    sim, task = PyBulletAdapter(), TASKS.get(task_name)()
    steps, wall, reset = 0, 0.0, 0.0
    for i in range(episodes):
        t0 = time.perf_counter()
        rec = run_episode(sim, task, FrozenReference(), 1_000_000 + i)
        wall += time.perf_counter() - t0
        steps += rec.steps
        t0 = time.perf_counter()
        task.reset(sim, 1_000_000 + i)
        reset += time.perf_counter() - t0
    sim.close()
    return steps / wall, steps / (wall - reset)


def episodes_per_second(workers: int, episodes: int) -> float:
    spec = WorkerSpec(sim="pybullet", method="reference")
    specs = [EpisodeSpec(t, i, 1_000_000 + i) for i in range(episodes // 2)
             for t in ("lift_can", "insert_tube")]
    t0 = time.perf_counter()
    n = sum(1 for _ in executors.run("processes", spec, specs, workers=workers))
    return n / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--steps", type=int, default=1000, help="raw adapter steps")
    ap.add_argument("--episodes", type=int, default=20, help="episodes per measurement")
    ap.add_argument("--json", help="also write the figures to this file")
    args = ap.parse_args()
    threadpool_limits(1)  # as in every harness worker (see harness/worker.py)

    out: dict[str, float] = {"raw_adapter_steps_per_s": raw_adapter_steps_per_second(args.steps)}
    for task in ("lift_can", "insert_tube"):
        whole, loop = harness_steps_per_second(task, args.episodes)
        out[f"harness_{task}_steps_per_s_with_resets"] = whole
        out[f"harness_{task}_steps_per_s_loop_only"] = loop
    for w in (1, 2):
        out[f"episodes_per_s_{w}_workers"] = episodes_per_second(w, args.episodes)

    print(f"{'measure':<40}{'value':>10}")
    for k, v in out.items():
        print(f"{k:<40}{v:>10.1f}")
    print(f"{'speed-up, 2 workers vs 1':<40}"
          f"{out['episodes_per_s_2_workers'] / out['episodes_per_s_1_workers']:>10.2f}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)


if __name__ == "__main__":
    main()
