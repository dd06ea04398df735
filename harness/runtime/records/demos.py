"""Demonstrations: the privileged expert on training seeds, recorded as what a
non-privileged policy may observe, in a robomimic-style HDF5 file that other tools read.

Each demonstration is one expert episode (`method=expert`, the same episodes), kept only if
it succeeds. Per control step it stores the observation *before* the action and the action
the expert commanded (the first of its chunk: one open-loop step per decision):

    data/                        attrs: env_args (JSON: robomimic's env_name (the task),
                                        type, env_kwargs (the run's identity: sim, engine,
                                        rollout, realism, code)), config (JSON: the
                                        DemoSpec), seeds_tried, total
    data/demo_<i>/               attrs: seed, num_samples
        actions         (T, 7)   delta_ee actions, absolute gripper command
        rewards, dones  (T,)     1 on the last step (every kept demo succeeds)
        obs/robot0_eef_pos (T, 3), robot0_eef_quat (T, 4), robot0_gripper_qpos (T, 2)
                                 proprioception as perceived (opening, command)
        obs/object      (T, 7 n + k) the task's scene estimate (Observation.objects,
                                 harness.tasks.perception): every body's estimated pose,
                                 then k estimated sizes; exactly what the scripted base
                                 believes at the hand-over
        obs/tactile_m   (T, 21)  marker descriptor m; obs/tactile_z (T, 45) if recorded
        obs/agentview_image, obs/robot0_eye_in_hand_image (T, S, S, 3) uint8, if recorded
        next_obs/...    (T, ...) the same keys after each action (the last one: the
                                 episode's final observation)
    mask/train                   the demo names (robomimic's filter key)

Keys follow robomimic's names where one exists, so its loaders (SequenceDataset with its
default settings) and viewers read the file.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from harness.kernel.types import Observation
from harness.runtime.episode.expert import ScriptedExpert
from harness.runtime.episode.method_api import EpisodeInfo, Privileged, TrainContext
from harness.runtime.episode.protocol import train_seed
from harness.runtime.episode.rollout import observe, run_episode
from harness.runtime.execution.jobs import Job, SimCost, WorkerContext

DEMO_FORMAT = 2  # bump when what is recorded changes (part of the cache key; 2: the
# object estimate is the task's perception model, harness.tasks.perception; next_obs)
ROBOMIMIC_GYM_TYPE = 2  # robomimic's EnvType for an environment of its own kind (not robosuite)
PROPRIO_KEYS = ("robot0_eef_pos", "robot0_eef_quat", "robot0_gripper_qpos")
IMAGE_KEYS = {"head": "agentview_image", "wrist": "robot0_eye_in_hand_image"}


@dataclass(frozen=True)
class DemoSpec:
    """One demonstration attempt: the expert on a training seed, and what to record."""

    task: str
    seed: int
    image_size: int = 64  # camera images S x S; 0: none
    tactile_z: bool = True  # the tactile-image summary z (about 40 ms a step)

    def __post_init__(self) -> None:
        if self.image_size < 0:
            raise ValueError(f"image_size must be >= 0 (0: no images), got {self.image_size}")


def observation_record(obs: Observation, spec: DemoSpec) -> dict[str, np.ndarray]:
    """The non-privileged part of one observation, under the HDF5 keys."""
    r = obs.robot
    out = {"robot0_eef_pos": np.asarray(r.ee_pose.p, dtype=float),
           "robot0_eef_quat": np.asarray(r.ee_pose.q, dtype=float),
           "robot0_gripper_qpos": np.array([r.gripper_opening, r.gripper_command]),
           "object": obs.objects(),
           "tactile_m": np.asarray(obs.tactile.m, dtype=float)}
    if spec.tactile_z:
        out["tactile_z"] = np.asarray(obs.tactile.z, dtype=float)
    if spec.image_size:
        for camera, key in IMAGE_KEYS.items():
            out[key] = obs.camera(camera, spec.image_size, spec.image_size)
    return out


class _RecordingExpert(ScriptedExpert):
    """The scripted expert (as `method=expert` runs it), recording as it goes."""

    def __init__(self, spec: DemoSpec) -> None:
        super().__init__()
        self.spec = spec
        self.steps: list[dict[str, np.ndarray]] = []
        self.actions: list[np.ndarray] = []
        self.world: Privileged | None = None

    def begin_episode(self, info: EpisodeInfo, privileged: Privileged | None) -> None:
        super().begin_episode(info, privileged)
        self.world = privileged  # the expert is privileged: the final observation is made
        # from it once the episode is over

    def final_observation(self) -> dict[str, np.ndarray]:
        w = self.world
        return observation_record(observe(w.sim, w.task, w.episode), self.spec)

    def act(self, obs: Observation, base_chunk: np.ndarray) -> np.ndarray:
        chunk = super().act(obs, base_chunk)
        self.steps.append(observation_record(obs, self.spec))
        self.actions.append(np.asarray(chunk[0], dtype=float))
        return chunk


@dataclass(frozen=True)
class DemoJob(Job):
    """One expert episode on a training seed: its recording if it succeeded, else None."""

    label: ClassVar[str] = "expert demonstrations"

    spec: DemoSpec

    def run(self, ctx: WorkerContext) -> dict[str, Any]:
        """{"seed", "sim_steps", "demo": the recording, or None if the expert failed}."""
        if ctx.rollout.open_loop_steps != 1:
            raise ValueError("demonstrations record one action per decision; "
                             f"open_loop_steps={ctx.rollout.open_loop_steps}")
        rec = _RecordingExpert(self.spec)
        with SimCost(ctx.sim) as cost:
            episode = run_episode(ctx.sim, ctx.task(self.spec.task), rec, ctx.base,
                                  self.spec.seed, ctx.rollout)
        if not episode.success:
            return {"seed": self.spec.seed, "sim_steps": cost.steps, "demo": None}
        # the last observation may have no action (the episode ended on its step)
        n = len(rec.actions)
        after = rec.steps[1:n] + [rec.final_observation()]
        obs = {k: np.stack([s[k] for s in rec.steps[:n]]) for k in rec.steps[0]}
        nxt = {k: np.stack([s[k] for s in after]) for k in rec.steps[0]}
        return {"seed": self.spec.seed, "sim_steps": cost.steps,
                "demo": {"seed": self.spec.seed, "obs": obs, "next_obs": nxt,
                         "actions": np.stack(rec.actions)}}


def save_demos(path: Path, demos: list[dict[str, Any]], env_args: dict[str, Any],
               config: dict[str, Any], seeds_tried: list[int], sim_steps: int | None = None
               ) -> Path:
    import h5py

    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    with h5py.File(tmp, "w") as f:
        data = f.create_group("data")
        data.attrs["env_args"] = json.dumps(robomimic_env_args(env_args), sort_keys=True)
        data.attrs["config"] = json.dumps(config, sort_keys=True)
        data.attrs["seeds_tried"] = json.dumps(seeds_tried)
        if sim_steps is not None:  # every attempt's control steps: what the data cost
            data.attrs["sim_steps"] = int(sim_steps)
        total = 0
        for i, d in enumerate(demos):
            g = data.create_group(f"demo_{i}")
            n = len(d["actions"])
            g.attrs["seed"], g.attrs["num_samples"] = int(d["seed"]), n
            g.create_dataset("actions", data=d["actions"])
            done = np.zeros(n)
            done[-1] = 1.0
            g.create_dataset("rewards", data=done)
            g.create_dataset("dones", data=done)
            for part in ("obs", "next_obs"):
                for key, value in d[part].items():
                    g.create_dataset(f"{part}/{key}", data=value,
                                     compression="gzip" if value.dtype == np.uint8 else None)
            total += n
        data.attrs["total"] = total
        f.create_dataset("mask/train", data=np.array([f"demo_{i}" for i in range(len(demos))],
                                                     dtype="S"))
    tmp.replace(path)  # a crash never leaves a half-written file under the cache's name
    return path


def load_demos(path: Path) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """(demos as {"seed", "obs": {key: array}, "actions"}, the file's attrs decoded)."""
    import h5py

    with h5py.File(path, "r") as f:
        data = f["data"]
        meta = {k: json.loads(data.attrs[k]) for k in ("env_args", "config", "seeds_tried")}
        meta["sim_steps"] = int(data.attrs["sim_steps"]) if "sim_steps" in data.attrs else None
        meta["env_args"] = meta["env_args"]["env_kwargs"]  # the run's identity and task
        names = sorted(data.keys(), key=lambda k: int(k.split("_")[1]))
        demos = [{"seed": int(data[n].attrs["seed"]), "actions": data[n]["actions"][()],
                  **{part: {k: v[()] for k, v in data[n][part].items()}
                     for part in ("obs", "next_obs")}} for n in names]
    return demos, meta


def demo_cost(path: Path) -> dict[str, int | None]:
    """What a demonstrations file cost: the expert's control steps over every attempt
    (None in files from before they were counted), the demonstrations and their steps."""
    import h5py

    with h5py.File(path, "r") as f:
        data = f["data"]
        steps = int(data.attrs["sim_steps"]) if "sim_steps" in data.attrs else None
        return {"sim_steps": steps, "demos": len(data.keys()),
                "demo_steps": int(data.attrs["total"])}


def robomimic_env_args(identity: dict[str, Any]) -> dict[str, Any]:
    """robomimic's env metadata (FileUtils.get_env_metadata_from_dataset reads env_name,
    type and env_kwargs): the harness task by name, as an environment of its own kind, with
    everything that made the recordings as its kwargs. The environment is the harness's
    (`harness run task=...`); robomimic cannot build it from this."""
    return {"env_name": identity["task"], "type": ROBOMIMIC_GYM_TYPE, "env_kwargs": identity}


def demo_config(spec: DemoSpec) -> dict[str, Any]:
    """What a file's recordings depend on besides the run's identity (no task, no seed)."""
    d = asdict(spec)
    del d["task"], d["seed"]
    return {**d, "format": DEMO_FORMAT}


DEMO_SEED_OFFSET = 5000  # demonstration seeds start here, apart from ViTaR's branch seeds
MAX_ATTEMPTS_FACTOR = 3  # an expert at >= 90% needs far fewer; more means a broken task


def collect_demos(ctx: TrainContext, task: str, count: int, image_size: int = 64,
                  tactile_z: bool = True) -> Path:
    """`count` successful expert demonstrations of `task` on training seeds, as one HDF5
    file in the run's dataset cache (reused by every method and run with the same
    identity), logged as the run's input dataset."""
    if count < 1:
        raise ValueError(f"demonstrations: count must be >= 1, got {count}")
    probe = DemoSpec(task, 0, image_size, tactile_z)
    key = json.dumps({**ctx.identity(), "task": task, "count": count,
                      "config": demo_config(probe)}, sort_keys=True)
    digest = hashlib.sha1(key.encode()).hexdigest()[:12]
    path = ctx.cache_dir / f"demos_{task}_{digest}.hdf5"
    if not path.exists():
        demos: list[dict[str, Any]] = []
        tried: list[int] = []
        steps = 0
        nxt = 0
        while len(demos) < count and nxt < MAX_ATTEMPTS_FACTOR * count:
            n = min(count - len(demos), MAX_ATTEMPTS_FACTOR * count - nxt)
            seeds = [train_seed(ctx.seed, DEMO_SEED_OFFSET + i) for i in range(nxt, nxt + n)]
            jobs = [DemoJob(DemoSpec(task, s, image_size, tactile_z)) for s in seeds]
            results = {r["seed"]: r for r in ctx.run(jobs)}
            demos += [results[s]["demo"] for s in seeds if results[s]["demo"] is not None]
            steps += sum(r["sim_steps"] for r in results.values())  # failures included
            tried += seeds
            nxt += n
        if len(demos) < count:
            raise RuntimeError(f"the {task} expert succeeded on {len(demos)} of {len(tried)} "
                               f"training seeds; {count} demonstrations were asked for")
        save_demos(path, demos[:count], {**ctx.identity(), "task": task}, demo_config(probe),
                   tried, steps)
    ctx.log_dataset(path, f"demos_{task}", digest)
    return path
