"""`method=expert`: the task's privileged scripted expert in place of the base's chunk. It
reads the true world, so it is the one method declared privileged: it shows that a task is
solvable in a simulator, and it is the demonstrator for methods that imitate."""

from __future__ import annotations

import numpy as np

from harness.kernel.catalog import METHODS
from harness.kernel.types import Observation
from harness.runtime.method import EpisodeInfo, Method, Privileged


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


METHODS.register("expert", "methods.expert:ScriptedExpert")
