"""The frozen base's API: what every method adapts, injected into the rollout (`base=`).

The paper's base is a frozen OpenVLA-OFT: it sees the cameras, proprioception and the
instruction, and emits a chunk of H delta_ee actions. A base is a class with the three
calls below; the implementations (the scripted reference, a remote VLA, learned policies)
live in harness.bases, each module registering itself in harness.kernel.catalog.BASES.

A base sees the observation a real robot gives (no raw contacts). Only a base that declares
itself `privileged` is handed the world at the start of an episode, to simulate its
perception; it must not read contacts or the simulator afterwards.
"""

from __future__ import annotations

import copy
from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from harness.kernel.chunk import ActionChunk
from harness.kernel.types import Observation
from harness.runtime.episode.method_api import EpisodeInfo, Privileged


class BasePolicy(ABC):
    name: str = "abstract"
    privileged: bool = False
    settings: type | None = None  # its settings dataclass, if it takes any

    def __init__(self, **config: Any) -> None:
        if config and self.settings is None:
            raise TypeError(f"base {self.name!r} takes no settings, got {sorted(config)}")
        self.config = config

    @abstractmethod
    def begin_episode(self, info: EpisodeInfo, privileged: Privileged | None,
                      chunk_size: int) -> None:
        """A new episode at its hand-over; chunks of `chunk_size` actions from now on."""

    @abstractmethod
    def act(self, obs: Observation) -> np.ndarray | ActionChunk:
        """The (chunk_size, 7) chunk for this observation: an array, or an ActionChunk
        whose actions are computed as they are read (harness.kernel.chunk)."""

    def fork(self, memo: dict[int, Any] | None = None) -> "BasePolicy":
        """An independent copy in the same state (restored-state branches continue the
        base from a decision point, once per branch). `memo` is a deepcopy memo shared with
        the episode record copied alongside, so what they share stays shared."""
        return copy.deepcopy(self, memo)

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release what it holds (a connection, a model)."""
