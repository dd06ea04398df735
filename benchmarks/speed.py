"""Speed benchmarks. One command, prints the figures and the targets they are held to:

    python -m benchmarks.speed            # or: make bench
    python -m benchmarks.speed --episodes 40 --json bench.json --sims pybullet maniskill
    python -m benchmarks.speed --vitar-run runs/<a vitar run>   # instead of a smoke-trained one
    python -m benchmarks.speed --publish docs/results/speed.md   # ... and the stamped table

Per adapter, at 20 Hz control, every rate counted on the same steps it is compared with:
  adapter  the adapter's delta_ee step holding a block (IK, joint targets, the gripper
           servo every substep, the pads' stick-slip update) plus both pads' contacts read
           every step; `engine` is those same steps over the time inside the engine's
           physics substeps alone (SimAdapter.timed);
  harness  whole episodes of the frozen reference through the run path, resets included
           (scene load, IK, scripted pre-phase, base chunks, observation, clipping, safety,
           judging), per task: every control step the adapter ran over the episodes' wall
           time; `adapter` is those same steps over the time inside the adapter's step;
  tactile  the tactile model's cost per control step, both pads, default resolution: the
           stick-slip update alone, markers + m, markers + images + m + z;
then episodes/s through the process executor with 1 and 2 workers (PyBullet, once every
worker has finished its first episode: the start-up is paid once per run, not per
episode), a ViTaR evaluation episode against the reference's on the same starts (one
worker, PyBullet), and robosuite's own OSC_POSE controller against bare MuJoCo.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from benchmarks.vitar_model import train_smoke_vitar, trained_tasks, vitar_spec
from harness.bases.scripted import ScriptedReference
from harness.checks.adapter_checks import held_block_rates
from harness.checks.tactile_checks import tactile_cost_ms
from harness.commandline.publish import publish
from harness.kernel.catalog import SIMS
from harness.runtime.episode.protocol import eval_seed
from harness.runtime.episode.rollout import run_episode
from harness.runtime.episode.simulator import make_sim
from harness.runtime.execution import executors
from harness.runtime.execution.jobs import EpisodeJob
from harness.runtime.execution.worker import Worker, WorkerSpec
from harness.tasks import TASKS
from methods.reference import FrozenReference

SEED = 1_000_000  # the benchmarks' episode seeds: in no protocol's cohort

# The targets (issue 14): (measure, comparison, bound).
TARGETS = {
    "harness_vs_adapter": (">=", 0.85),
    "adapter_vs_engine": (">=", 0.50),
    "speedup_2_workers": (">=", 1.8),
    "vitar_vs_reference_step": ("<=", 1.5),
    "vitar_vs_reference_episode": ("<=", 1.5),
    "tactile_ms_per_step_markers": ("<=", 2.0),
    "tactile_ms_per_step_images": ("<=", 10.0),
}


def harness_rates(sim, task_name: str, episodes: int) -> tuple[float, float]:
    """(control steps/s of whole reference episodes, resets included; the adapter's rate
    on those same steps)."""
    task = TASKS.get(task_name)()
    with sim.timed() as clock:
        t0 = time.perf_counter()
        for i in range(episodes):
            run_episode(sim, task, FrozenReference(), ScriptedReference(), SEED + i)
        wall = time.perf_counter() - t0
    return clock.steps / wall, clock.steps / clock.step_seconds


def episodes_per_second(worker_counts: tuple[int, ...], episodes: int, repeats: int = 3
                        ) -> dict[int, float]:
    """Steady-state episodes/s per worker count, the best of `repeats` rounds (this VM's
    throughput moves by 20% between runs; the best is the least disturbed). Each round runs
    every count once, one after the other, so a slow period hits them alike. Counted from
    the moment every worker has returned its first episode (each has built its simulator)
    to the last episode."""
    spec = WorkerSpec(sim="pybullet", method="reference")
    jobs = [EpisodeJob(t, i, SEED + i) for i in range(episodes // 2)
            for t in ("lift_can", "insert_tube")]
    best = dict.fromkeys(worker_counts, 0.0)
    for _ in range(repeats):
        for workers in worker_counts:
            stamps = [time.perf_counter() for _ in executors.run("processes", spec, jobs,
                                                                 workers=workers)]
            warm = stamps[workers - 1]
            best[workers] = max(best[workers], (len(stamps) - workers) / (stamps[-1] - warm))
    return best


def vitar_vs_reference(run: Path, episodes: int, repeats: int = 3) -> dict[str, float]:
    """A ViTaR evaluation against the reference on the same evaluation starts of the run's
    tasks, one worker each, after a warm-up episode: seconds per episode and per control
    step (pre-phase included). Per step is the method's own cost: a ViTaR episode that
    saves a grasp the reference drops runs longer, and no speed-up can change that.

    The two alternate episode by episode (ViTaR's, then the reference's on the same start),
    so a slow period of the machine costs both alike; the figures are the medians of
    `repeats` passes over the starts."""
    tasks = trained_tasks(run)
    jobs = [EpisodeJob(t, i, eval_seed(0, i)) for t in tasks for i in range(episodes)]
    specs = {"vitar": vitar_spec(run),
             "reference": WorkerSpec(sim="pybullet", method="reference")}
    workers = {name: Worker(spec) for name, spec in specs.items()}
    passes: list[dict[str, float]] = []
    try:
        for worker in workers.values():
            worker(jobs[0])
        for _ in range(repeats):
            wall = dict.fromkeys(workers, 0.0)
            clocks = {}
            with workers["vitar"].ctx.sim.timed() as clocks["vitar"], \
                    workers["reference"].ctx.sim.timed() as clocks["reference"]:
                for job in jobs:
                    for name, worker in workers.items():
                        t0 = time.perf_counter()
                        worker(job)
                        wall[name] += time.perf_counter() - t0
            out = {}
            for name in workers:
                out[f"{name}_episode_s"] = wall[name] / len(jobs)
                out[f"{name}_step_ms"] = wall[name] / clocks[name].steps * 1e3
            out["vitar_vs_reference_episode"] = (out["vitar_episode_s"]
                                                 / out["reference_episode_s"])
            out["vitar_vs_reference_step"] = out["vitar_step_ms"] / out["reference_step_ms"]
            passes.append(out)
    finally:
        for worker in workers.values():
            worker.close()
    return {key: float(np.median([p[key] for p in passes])) for key in passes[0]}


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
    ap.add_argument("--worker-episodes", type=int, default=120,
                    help="episodes per executor measurement (1 and 2 workers)")
    ap.add_argument("--sims", nargs="*", default=SIMS.names())
    ap.add_argument("--vitar-run", help="a finished vitar run folder (default: train a "
                                        "smoke one in a temporary folder first)")
    ap.add_argument("--json", help="also write the figures to this file")
    ap.add_argument("--publish", help="also write them as a stamped Markdown table here")
    args = ap.parse_args()
    threadpool_limits(1)  # as in every harness worker (see harness/runtime/execution/worker.py)

    out: dict[str, float] = {}
    for name in args.sims:
        sim = make_sim(name)
        adapter, engine = held_block_rates(sim, args.steps)
        out[f"{name}/engine_steps_per_s"] = engine
        out[f"{name}/adapter_steps_per_s"] = adapter
        out[f"{name}/adapter_vs_engine"] = adapter / engine
        ratios = []
        for task in TASKS.names():
            whole, steps_alone = harness_rates(sim, task, args.episodes)
            out[f"{name}/harness_{task}_steps_per_s"] = whole
            out[f"{name}/harness_{task}_vs_adapter"] = whole / steps_alone
            ratios.append(whole / steps_alone)
        out[f"{name}/harness_vs_adapter"] = min(ratios)
        for key, ms in tactile_cost_ms(sim).items():
            out[f"{name}/{key}"] = ms
        sim.close()
    for w, rate in episodes_per_second((1, 2), args.worker_episodes).items():
        out[f"pybullet/episodes_per_s_{w}_workers"] = rate
    out["pybullet/speedup_2_workers"] = (out["pybullet/episodes_per_s_2_workers"]
                                         / out["pybullet/episodes_per_s_1_workers"])
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(args.vitar_run) if args.vitar_run else train_smoke_vitar(Path(tmp))
        for key, value in vitar_vs_reference(run, args.episodes).items():
            out[f"pybullet/{key}"] = value
    osc, bare = robosuite_osc_steps_per_second()
    out["robosuite/own_osc_env_steps_per_s"] = osc
    out["robosuite/bare_mujoco_steps_per_s"] = bare

    print(f"{'measure':<56}{'value':>10}")
    for k, v in out.items():
        print(f"{k:<56}{v:>10.2f}")
    print()
    print(targets_table(out))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
    if args.publish:
        text = f"Machine: {machine()}.\n\n" + markdown(out) + "\n\n" + targets_table(out)
        print(f"published: {publish(args.publish, 'Speed', text, SPEED_NOTES)}")


def targets_table(out: dict[str, float]) -> str:
    """Every figure the targets bound, against its bound (harness_vs_adapter: the lowest
    task's)."""
    rows = ["| target | measured | bound | met |", "|---|---|---|---|"]
    for key, value in out.items():
        measure = key.split("/", 1)[1]
        if measure in TARGETS:
            op, bound = TARGETS[measure]
            met = value >= bound if op == ">=" else value <= bound
            rows.append(f"| {key} | {value:.2f} | {op} {bound} | {'yes' if met else 'NO'} |")
    return "\n".join(rows)


SPEED_NOTES = """Control steps per second at 20 Hz on this machine (2 cores, no GPU), one BLAS
thread. `adapter` is the contract's step holding a block (IK, the gripper servo on every
substep, the pads' update) with both pads' contacts read; `engine` is the same steps over
the time inside the engine's physics substeps alone. `harness` is whole episodes of the
frozen reference, resets included, as every control step the adapter ran over the wall
time; `harness_<task>_vs_adapter` is that over the adapter's rate on the same steps.
`tactile` is milliseconds per control step of the tactile model for both pads. The
episodes/s of 1 and 2 workers are counted once every worker has returned its first
episode. Figures move by 10-30% with machine load."""


def machine() -> str:
    """The CPU the figures come from. Absolute rates (and the tactile milliseconds) move
    with it: the same code ran its engines 2.1x faster on the machine of an earlier page."""
    model, avx512 = platform.processor() or "unknown CPU", False
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        text = cpuinfo.read_text()
        names = [line.split(":", 1)[1].strip() for line in text.splitlines()
                 if line.startswith("model name")]
        model, avx512 = (names[0] if names else model), "avx512f" in text
    return f"{model}, {os.cpu_count()} cores, {'with' if avx512 else 'without'} AVX-512"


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
