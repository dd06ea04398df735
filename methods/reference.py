"""The frozen references: `reference` executes the contact-blind base policy's chunk as it
is; `expert` replaces it with the task's privileged scripted expert (for demonstrations and
for checking that a task is solvable)."""

from __future__ import annotations

import numpy as np

from harness.types import Observation
from methods.base import Method


class FrozenReference(Method):
    """The paper's frozen OpenVLA-OFT stands here: the reference chunk, unmodified."""

    name = "reference"

    def act(self, obs: Observation, reference_chunk: np.ndarray) -> np.ndarray:
        return reference_chunk


class ScriptedExpert(Method):
    name = "expert"
    privileged = True

    def begin_episode(self, task, ep, sim) -> None:
        self._policy = task.expert(sim, ep)

    def act(self, obs: Observation, reference_chunk: np.ndarray) -> np.ndarray:
        self._policy.chunk_size = len(reference_chunk)
        return self._policy.act(obs)
