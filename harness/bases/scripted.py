"""`base=scripted`: each task's contact-blind reference script (harness.tasks), the default
frozen base. No 7B model runs on this CPU, so the base standing where the paper's
OpenVLA-OFT stands is a script whose imperfect perception is simulated from the scene
through seeded error (privileged only at the hand-over, to draw that error)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from harness.kernel.catalog import BASES
from harness.kernel.chunk import ActionChunk
from harness.kernel.types import Observation
from harness.runtime.episode.base_api import BasePolicy
from harness.runtime.episode.method_api import EpisodeInfo, Privileged
from harness.tasks.base import task_rng


@dataclass(frozen=True)
class ScriptedSettings:
    # Scales the standard deviation of every Gaussian error the script's perception draws
    # (a task's believed pose, size or angle): 1 is the task's own; 2 is a deliberately
    # worse base (the regression checks' degraded run). 0 makes those estimates exact.
    perception_noise: float = 1.0

    def __post_init__(self) -> None:
        v = self.perception_noise
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                or v < 0:
            raise ValueError(f"scripted base perception_noise must be a number >= 0, got {v!r}")


class _ScaledNormal:
    """A generator whose normal() draws have their scale multiplied by `k`; the same
    underlying draws, so k = 1 gives exactly the task's own stream."""

    def __init__(self, rng: np.random.Generator, k: float) -> None:
        self._rng, self._k = rng, k

    def normal(self, loc=0.0, scale=1.0, size=None):
        return self._rng.normal(loc, np.multiply(scale, self._k), size)

    def __getattr__(self, name: str):
        return getattr(self._rng, name)


class ScriptedReference(BasePolicy):
    """The task's contact-blind reference script (Task.reference), with its perception
    error drawn from the episode seed's own "reference" stream."""

    name = "scripted"
    privileged = True  # its beliefs are simulated from the scene at the hand-over
    settings = ScriptedSettings

    def __init__(self, **config: Any) -> None:
        super().__init__(**config)
        self.scripted = ScriptedSettings(**config)

    def begin_episode(self, info: EpisodeInfo, privileged: Privileged | None,
                      chunk_size: int) -> None:
        if privileged is None:
            raise ValueError("the scripted base simulates its perception from the scene; "
                             "it needs the episode's world")
        task, ep = privileged.task, privileged.episode
        rng = task_rng(task.name, ep.seed, "reference")
        if self.scripted.perception_noise != 1.0:
            rng = _ScaledNormal(rng, self.scripted.perception_noise)
        self._script = task.reference(privileged.sim, ep, rng)
        self._script.chunk_size = chunk_size

    def act(self, obs: Observation) -> ActionChunk:
        return self._script.act(obs)


BASES.register("scripted", ScriptedReference, ScriptedSettings)
