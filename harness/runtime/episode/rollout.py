"""One episode: base chunk -> method -> per-action clipping -> execute -> safety checks.

An episode is a pure function of (task, base, method config, episode seed) on a given
adapter: the adapter starts from a clean engine, and every random draw comes from a named
stream of the episode seed (tasks.base.task_rng). The frozen base is given to the rollout,
never looked up from the task; the method and the base see the observation a real robot
gives, with raw engine contacts only for a method that declares itself privileged.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from harness.kernel.chunk import ActionChunk, as_chunk
from harness.kernel.sim import SimAdapter
from harness.kernel.types import GRIPPER_MAX, PADS, EpisodeRecord, Observation
from harness.runtime.episode.base_api import BasePolicy
from harness.runtime.episode.method_api import EpisodeInfo, Method, Privileged
from harness.runtime.episode.protocol import admit
from harness.tactile.gel import press_depth_mm
from harness.tasks.base import Episode, Task
from harness.tasks.perception import estimate


@dataclass(frozen=True)
class RolloutConfig:
    """Execution and safety limits shared by every method (the paper's values)."""

    chunk_size: int = 8
    # Steps executed open-loop per decision. The paper executes one (num_open_loop_steps=1);
    # so does the default here: the scripted reference is cheap to query every step.
    open_loop_steps: int = 1
    max_translation: float = 0.03  # m per action, per axis
    max_rotation: float = 0.2  # rad per action, per axis
    max_gripper_change: float = 0.02  # m per action (the gripper command is absolute)
    max_press_mm: float = 8.0  # gel press depth beyond which the episode is unsafe

    def __post_init__(self) -> None:
        if self.chunk_size < 1:
            raise ValueError(f"chunk_size must be >= 1, got {self.chunk_size}")
        if not 1 <= self.open_loop_steps <= self.chunk_size:
            raise ValueError(f"open_loop_steps must be in [1, chunk_size={self.chunk_size}], "
                             f"got {self.open_loop_steps}")


def clip_action(action: np.ndarray, gripper_now: float, cfg: RolloutConfig) -> np.ndarray:
    a = np.array(action, dtype=float)
    a[:3] = np.clip(a[:3], -cfg.max_translation, cfg.max_translation)
    a[3:6] = np.clip(a[3:6], -cfg.max_rotation, cfg.max_rotation)
    lo = max(0.0, gripper_now - cfg.max_gripper_change)
    hi = min(GRIPPER_MAX, gripper_now + cfg.max_gripper_change)
    a[6] = np.clip(a[6], lo, hi)
    return a


def observe(sim: SimAdapter, task: Task, ep: Episode, privileged: bool = False
            ) -> Observation:
    """What a policy sees now: proprioception (as perceived), the instruction, cameras and
    the task's scene estimate on demand, both pads' tactile reading; raw engine contacts
    only if `privileged`."""
    s = sim.state()
    step = s.step - ep.handover_step
    return Observation(step=step, instruction=task.instruction, robot=sim.perceived_robot(),
                       contacts=engine_contacts(sim) if privileged else {},
                       _render=sim.render, tactile=sim.tactile_reading(),
                       _estimate=lambda: estimate(sim, task, ep, step))


def engine_contacts(sim: SimAdapter) -> dict[str, list]:
    return {pad: sim.contacts(pad) for pad in PADS}


def press_mm(sim: SimAdapter) -> float:
    """Deepest gel press over both pads, from each pad's total normal load (the harness's
    own safety check, which reads the engine)."""
    loads = [sum(c.normal_force for c in sim.contacts(pad)) for pad in PADS]
    return float(press_depth_mm(max(loads)))


def episode_info(task: Task) -> EpisodeInfo:
    return EpisodeInfo(task.name, task.instruction, task.horizon)


def start_episode(sim: SimAdapter, task: Task, base: BasePolicy, seed: int,
                  cfg: RolloutConfig) -> Episode:
    """Reset to the hand-over and start the base on it (on a seed the current work may
    use: protocol.admit)."""
    admit(seed)
    ep = task.reset(sim, seed)
    access = Privileged(task, ep, sim)
    base.begin_episode(episode_info(task), access if base.privileged else None,
                       cfg.chunk_size)
    return ep


@dataclass
class Progress:
    """Counters of one rollout (an episode or a branch)."""

    steps: int = 0
    clipped: int = 0
    max_press: float = 0.0


def execute(sim: SimAdapter, task: Task, ep: Episode, action: np.ndarray, cfg: RolloutConfig,
            progress: Progress) -> str | None:
    """Clip and execute one action, then judge: the stop reason ("success", an early-stop
    reason, "press", "invalid_action") or None to go on. Shared by episodes and branches."""
    if not np.all(np.isfinite(action)):
        return "invalid_action"
    a = clip_action(action, sim.gripper_command, cfg)
    progress.clipped += int(not _close(a, action))
    sim.step(a)
    progress.steps += 1
    progress.max_press = max(progress.max_press, press_mm(sim))
    reason = task.early_stop(sim, ep)
    if progress.max_press > cfg.max_press_mm:
        reason = "press"
    if reason:
        return reason
    return "success" if task.success(sim, ep) else None


def _close(a: np.ndarray, b: np.ndarray) -> bool:
    """np.allclose(a, b) for finite arrays (its default tolerances), without its handling
    of infinities and NaNs, which costs more than the comparison."""
    return bool(np.all(np.abs(a - b) <= 1e-8 + 1e-5 * np.abs(b)))


def check_chunk(chunk: ActionChunk | np.ndarray, cfg: RolloutConfig) -> np.ndarray:
    """The actions of a method's chunk that run: its first open_loop_steps (of a lazy
    chunk, only those are computed)."""
    chunk = as_chunk(chunk)
    if chunk.ndim != 2 or chunk.shape[1] != 7 or len(chunk) < cfg.open_loop_steps:
        raise ValueError(f"method returned a chunk of shape {chunk.shape}; expected "
                         f"(>= {cfg.open_loop_steps}, 7)")
    return chunk[:cfg.open_loop_steps]


def run_episode(sim: SimAdapter, task: Task, method: Method, base: BasePolicy, seed: int,
                cfg: RolloutConfig | None = None,
                watch: Callable[[Observation], None] | None = None) -> EpisodeRecord:
    """Run one episode to success, an early stop, or the horizon; errors become failures.
    `watch` sees each decision's observation (episode videos); it must not change it."""
    cfg = cfg or RolloutConfig()
    t0 = time.perf_counter()
    progress = Progress()
    ep: Episode | None = None
    try:
        ep = start_episode(sim, task, base, seed, cfg)
        method.begin_episode(episode_info(task),
                             Privileged(task, ep, sim) if method.privileged else None)
        stop = None
        while progress.steps < task.horizon and stop is None:
            obs = observe(sim, task, ep)
            if watch is not None:
                watch(obs)
            base_chunk = as_chunk(base.act(obs))
            seen = replace(obs, contacts=engine_contacts(sim)) if method.privileged else obs
            for action in check_chunk(method.act(seen, base_chunk), cfg):
                stop = execute(sim, task, ep, action, cfg, progress)
                if stop is not None or progress.steps >= task.horizon:
                    break
        stop = stop or "horizon"
        return EpisodeRecord(task.name, -1, int(seed), stop == "success",
                             unsafe=stop not in ("success", "horizon"), stop_reason=stop,
                             steps=progress.steps, progress=task.progress(sim, ep),
                             seconds=time.perf_counter() - t0, clipped_actions=progress.clipped,
                             max_press_mm=progress.max_press, max_slip_m=ep.max_slip)
    except Exception as exc:  # an episode that raises is a counted failure, never dropped
        return EpisodeRecord(task.name, -1, int(seed), False, unsafe=False, stop_reason="error",
                             steps=progress.steps, progress=0.0,
                             seconds=time.perf_counter() - t0,
                             clipped_actions=progress.clipped, max_press_mm=progress.max_press,
                             max_slip_m=ep.max_slip if ep else 0.0,
                             error=f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=4)}")
