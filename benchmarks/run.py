"""Speed benchmarks. One command, prints the figures:

    python -m benchmarks.run            # or: make bench
    python -m benchmarks.run --episodes 40 --json bench.json --sims pybullet maniskill
    python -m benchmarks.run --publish docs/results/speed.md   # ... and the stamped table

Per adapter, on the same held-block scene and at 20 Hz control:
  engine   bare physics substeps for one control period (the engine's own speed);
  adapter  the adapter's delta_ee step (IK, joint targets, gripper servo every substep)
           plus both pads' contacts read every step;
  harness  full episodes through the run path (reset and pre-phase, reference chunks,
           observation, clipping, safety, judging), per task, with and without resets;
  tactile  the tactile model's cost per control step, both pads, default resolution: the
           stick-slip update alone, markers + m, markers + images + m + z;
then episodes/s through the process executor with 1 and 2 workers (PyBullet), and
robosuite's own OSC_POSE controller against bare MuJoCo, for the robosuite decision.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from threadpoolctl import threadpool_limits

from harness.checks.adapter import engine_steps_per_second, raw_steps_per_second
from harness.checks.tactile import tactile_cost_ms
from harness.commands.publish import publish
from harness.kernel.catalog import SIMS
from harness.runtime import executors
from harness.runtime.bases import ScriptedReference
from harness.runtime.jobs import EpisodeJob
from harness.runtime.rollout import run_episode
from harness.runtime.simulator import make_sim
from harness.runtime.worker import WorkerSpec
from harness.tasks import TASKS
from methods.reference import FrozenReference


def harness_steps_per_second(sim, task_name: str, episodes: int) -> tuple[float, float]:
    """Policy steps/s of whole episodes (resets included) and of the steps alone (the
    reset + pre-phase time, measured separately on the same seeds, taken out)."""
    task = TASKS.get(task_name)()
    steps, wall, reset = 0, 0.0, 0.0
    for i in range(episodes):
        t0 = time.perf_counter()
        rec = run_episode(sim, task, FrozenReference(), ScriptedReference(), 1_000_000 + i)
        wall += time.perf_counter() - t0
        steps += rec.steps
        t0 = time.perf_counter()
        task.reset(sim, 1_000_000 + i)
        reset += time.perf_counter() - t0
    return steps / wall, steps / (wall - reset)


def episodes_per_second(workers: int, episodes: int) -> float:
    spec = WorkerSpec(sim="pybullet", method="reference")
    specs = [EpisodeJob(t, i, 1_000_000 + i) for i in range(episodes // 2)
             for t in ("lift_can", "insert_tube")]
    t0 = time.perf_counter()
    n = sum(1 for _ in executors.run("processes", spec, specs, workers=workers))
    return n / (time.perf_counter() - t0)


def robosuite_osc_steps_per_second(steps: int = 200) -> tuple[float, float]:
    """robosuite's Lift with its own OSC_POSE controller (env.step at 20 Hz) against bare
    mj_step for the same control period on the same model."""
    import logging

    import mujoco
    import robosuite

    logging.getLogger("robosuite").setLevel(logging.ERROR)
    env = robosuite.make("Lift", robots="Panda", has_renderer=False,
                         has_offscreen_renderer=False, use_camera_obs=False,
                         control_freq=20, horizon=10_000, ignore_done=True)
    env.reset()
    action = np.zeros(env.action_spec[0].shape)
    t0 = time.perf_counter()
    for k in range(steps):
        action[2] = 0.2 * (-1) ** k
        env.step(action)
    osc = steps / (time.perf_counter() - t0)
    m, d = env.sim.model._model, env.sim.data._data
    substeps = int(round(1.0 / (20 * m.opt.timestep)))
    t0 = time.perf_counter()
    for _ in range(steps):
        for _ in range(substeps):
            mujoco.mj_step(m, d)
    bare = steps / (time.perf_counter() - t0)
    env.close()
    return osc, bare


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--steps", type=int, default=500, help="steps per raw measurement")
    ap.add_argument("--episodes", type=int, default=20, help="episodes per measurement")
    ap.add_argument("--sims", nargs="*", default=SIMS.names())
    ap.add_argument("--json", help="also write the figures to this file")
    ap.add_argument("--publish", help="also write them as a stamped Markdown table here")
    args = ap.parse_args()
    threadpool_limits(1)  # as in every harness worker (see harness/runtime/worker.py)

    out: dict[str, float] = {}
    for name in args.sims:
        sim = make_sim(name)
        out[f"{name}/engine_steps_per_s"] = engine_steps_per_second(sim, args.steps)
        out[f"{name}/adapter_steps_per_s"] = raw_steps_per_second(sim, args.steps)
        for task in TASKS.names():
            whole, loop = harness_steps_per_second(sim, task, args.episodes)
            out[f"{name}/harness_{task}_steps_per_s_with_resets"] = whole
            out[f"{name}/harness_{task}_steps_per_s_loop_only"] = loop
        for key, ms in tactile_cost_ms(sim).items():
            out[f"{name}/{key}"] = ms
        sim.close()
    for w in (1, 2):
        out[f"pybullet/episodes_per_s_{w}_workers"] = episodes_per_second(w, args.episodes)
    osc, bare = robosuite_osc_steps_per_second()
    out["robosuite/own_osc_env_steps_per_s"] = osc
    out["robosuite/bare_mujoco_steps_per_s"] = bare

    print(f"{'measure':<56}{'value':>10}")
    for k, v in out.items():
        print(f"{k:<56}{v:>10.1f}")
    speedup = out["pybullet/episodes_per_s_2_workers"] / out["pybullet/episodes_per_s_1_workers"]
    print(f"{'pybullet/speed-up, 2 workers vs 1':<56}{speedup:>10.2f}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
    if args.publish:
        print(f"published: {publish(args.publish, 'Speed', markdown(out), SPEED_NOTES)}")


SPEED_NOTES = """Control steps per second at 20 Hz on this machine (2 cores, no GPU), one BLAS
thread: `engine` is bare physics for one control period; `adapter` adds the contract's IK,
the gripper servo on every substep and both pads' contacts; `harness` is whole episodes of
the frozen reference through the rollout (observation, base chunk, clipping, judging),
with resets and without them; `tactile` is milliseconds per control step of the tactile
model for both pads. Figures move by 10-30% with machine load."""


def _figure(v: float) -> str:
    return f"{v:,.0f}" if v >= 100 else f"{v:.2f}"


def markdown(out: dict[str, float]) -> str:
    """One row per measure, one column per simulator."""
    sims = sorted({k.split("/", 1)[0] for k in out})
    measures = list(dict.fromkeys(k.split("/", 1)[1] for k in out))
    rows = ["| measure | " + " | ".join(sims) + " |", "|---|" + "---|" * len(sims)]
    for m in measures:
        cells = [_figure(out[f"{s}/{m}"]) if f"{s}/{m}" in out else "-" for s in sims]
        rows.append(f"| {m} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


if __name__ == "__main__":
    main()
