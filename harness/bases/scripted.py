"""`base=scripted`: each task's contact-blind reference script (harness.tasks), the default
frozen base. No 7B model runs on this CPU, so the base standing where the paper's
OpenVLA-OFT stands is a script whose imperfect perception is the task's camera-driven
scene estimate (harness.tasks.perception), the same one every non-privileged policy reads
(privileged only at the hand-over, to make that estimate)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from harness.kernel.catalog import BASES
from harness.kernel.chunk import ActionChunk
from harness.kernel.types import Observation
from harness.runtime.episode.base_api import BasePolicy
from harness.runtime.episode.method_api import EpisodeInfo, Privileged
from harness.tasks.base import task_rng
from harness.tasks.perception import SceneEstimate, estimate


@dataclass(frozen=True)
class ScriptedSettings:
    # Scales the standard deviation of every error of the estimate the script forms its
    # beliefs from (harness.tasks.perception): 1 is the task's own, the very estimate
    # `Observation.objects()` reports; 2 is a deliberately worse base (the regression
    # checks' degraded run); 0 makes its estimate exact.
    perception_noise: float = 1.0

    def __post_init__(self) -> None:
        v = self.perception_noise
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                or v < 0:
            raise ValueError(f"scripted base perception_noise must be a number >= 0, got {v!r}")


class ScriptedReference(BasePolicy):
    """The task's contact-blind reference script (Task.reference). Its beliefs are the
    task's scene estimate at the hand-over (what a non-privileged policy's
    `Observation.objects()` reports at that step); its own guesses come from the episode
    seed's "reference" stream."""

    name = "scripted"
    privileged = True  # it reads the estimate, which is made from the scene
    settings = ScriptedSettings

    def __init__(self, **config: Any) -> None:
        super().__init__(**config)
        self.scripted = ScriptedSettings(**config)
        self.belief: SceneEstimate | None = None

    def begin_episode(self, info: EpisodeInfo, privileged: Privileged | None,
                      chunk_size: int) -> None:
        if privileged is None:
            raise ValueError("the scripted base simulates its perception from the scene; "
                             "it needs the episode's world")
        task, ep, sim = privileged.task, privileged.episode, privileged.sim
        self.belief = estimate(sim, task, ep, sim.step_count - ep.handover_step,
                               self.scripted.perception_noise)
        rng = task_rng(task.name, ep.seed, "reference")
        self._script = task.reference(sim, ep, self.belief, rng)
        self._script.chunk_size = chunk_size

    def act(self, obs: Observation) -> ActionChunk:
        return self._script.act(obs)


BASES.register("scripted", ScriptedReference, ScriptedSettings)
