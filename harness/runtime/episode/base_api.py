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
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from harness.kernel.chunk import ActionChunk
from harness.kernel.types import Observation
from harness.runtime.episode.method_api import EpisodeInfo, Privileged


@dataclass(frozen=True)
class BaseContext:
    """What a base may use to find what it loads, in the run's process before any worker
    starts (BasePolicy.prepare): the run's tasks and simulator, its MLflow store, and a
    folder kept across runs for what it fetches."""

    tasks: tuple[str, ...]
    sim: str
    client: Any  # an MlflowClient of the run's store
    find_run: Callable[[str], Any]  # latest[:tag=value,...], a run id or a run name -> a run
    cache_dir: Path


class BasePolicy(ABC):
    name: str = "abstract"
    privileged: bool = False
    settings: type | None = None  # its settings dataclass, if it takes any

    def __init__(self, **config: Any) -> None:
        if config and self.settings is None:
            raise TypeError(f"base {self.name!r} takes no settings, got {sorted(config)}")
        self.config = config

    @classmethod
    def prepare(cls, config: dict[str, Any], ctx: BaseContext) -> dict[str, Any]:
        """The settings the run's workers build this base with, from the user's. A base
        that loads models finds and fetches them here, once; most take theirs as given."""
        return config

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
