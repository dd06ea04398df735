"""What a trained ViTaR chooses in deployment, against its base alone on the same starts, on
calibration seeds (never the evaluation cohort):

    python scripts/decision_probe.py RUN_FOLDER TASK [--episodes 80] [--json out.json]

RUN_FOLDER is a finished `harness run method=vitar` folder (its models are used as they
are; the base is the scripted one). Prints both success counts, the discordant episodes,
how often each choice was made (0 = the base), and for the episodes the base wins and ViTaR
loses: the choices and ViTaR's stop reason and length. The held-out branch groups judge one
decision each; this shows what a whole episode of decisions does.
"""

from __future__ import annotations

import argparse
import collections
import json
import statistics
from pathlib import Path

from threadpoolctl import threadpool_limits

from benchmarks.vitar_model import vitar_spec
from harness.runtime.episode.protocol import calibration_seed, seed_use
from harness.runtime.execution.jobs import EpisodeJob
from harness.runtime.execution.worker import Worker, WorkerSpec
from methods.vitar import policy


def probe(run: Path, task: str, episodes: int) -> list[dict]:
    choices: list[list[int]] = []
    choose = policy.TaskPolicy.choose

    def recorded(self, x):
        choice, ev = choose(self, x)
        choices[-1].append(int(choice))
        return choice, ev

    policy.TaskPolicy.choose = recorded
    vitar, base = Worker(vitar_spec(run)), Worker(WorkerSpec(sim="pybullet", method="reference"))
    rows = []
    try:
        with seed_use("calibration"):
            for i in range(episodes):
                job = EpisodeJob(task, i, calibration_seed(0, i))
                choices.append([])
                v, r = vitar(job), base(job)
                rows.append({"seed": job.seed, "vitar": v.success, "base": r.success,
                             "vitar_stop": v.stop_reason, "base_stop": r.stop_reason,
                             "vitar_steps": v.steps, "base_steps": r.steps,
                             "choices": choices[-1]})
    finally:
        policy.TaskPolicy.choose = choose
        vitar.close()
        base.close()
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("task")
    ap.add_argument("--episodes", type=int, default=80)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    threadpool_limits(1)  # as in every harness worker
    rows = probe(args.run, args.task, args.episodes)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    n = len(rows)
    lost = [r for r in rows if r["base"] and not r["vitar"]]
    print(f"{args.task}, {n} calibration episodes: ViTaR {sum(r['vitar'] for r in rows)}, "
          f"base alone {sum(r['base'] for r in rows)}; ViTaR only "
          f"{sum(r['vitar'] and not r['base'] for r in rows)}, base only {len(lost)}")
    print("choices (0 = the base):", dict(sorted(collections.Counter(
        c for r in rows for c in r["choices"]).items())))
    print("residuals chosen per episode, median:",
          statistics.median(sum(c != 0 for c in r["choices"]) for r in rows))
    if lost:
        print("episodes the base wins and ViTaR loses: residuals chosen, median "
              f"{statistics.median(sum(c != 0 for c in r['choices']) for r in lost)}; "
              f"ViTaR's stops {dict(collections.Counter(r['vitar_stop'] for r in lost))}; "
              f"steps ViTaR/base, median {statistics.median(r['vitar_steps'] for r in lost)}"
              f"/{statistics.median(r['base_steps'] for r in lost)}")


if __name__ == "__main__":
    main()
