"""The task's privileged scripted expert in place of the base's chunk (`method=expert`,
registered by methods.expert). It reads the true world: it shows that a task is solvable in
a simulator, and it is the demonstrator whose episodes the demonstrations record
(harness.runtime.records.demos), which is why it lives below the methods layer."""

from __future__ import annotations

import numpy as np

from harness.kernel.types import Observation
from harness.runtime.episode.method_api import EpisodeInfo, Method, Privileged


class ScriptedExpert(Method):
    name = "expert"
    privileged = True

    def begin_episode(self, info: EpisodeInfo, privileged: Privileged | None) -> None:
        if privileged is None:
            raise ValueError("the scripted expert reads the world; it needs privileged access")
        self._policy = privileged.task.expert(privileged.sim, privileged.episode)

    def act(self, obs: Observation, base_chunk: np.ndarray) -> np.ndarray:
        self._policy.chunk_size = len(base_chunk)
        return self._policy.act(obs)
