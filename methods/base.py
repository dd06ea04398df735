"""The method API: a small interface in the manner of Stable-Baselines3's BaseAlgorithm.

A method sees the observation and the frozen reference's chunk at each decision and returns
the chunk to execute. Methods that train implement `learn`; the harness calls it before the
evaluation protocol, on training seeds only. Only privileged methods (the expert) may read
the simulator; everything else must work from the Observation alone.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, Any

import numpy as np

from harness.types import Observation

if TYPE_CHECKING:
    from adapters.base import SimAdapter
    from harness.tasks.base import Episode, Task


class Method(ABC):
    name: str = "abstract"
    privileged: bool = False  # True only for methods that may read the true world state
    trains: bool = False

    def __init__(self, **config: Any) -> None:
        self.config = config

    def begin_episode(self, task: "Task", ep: "Episode", sim: "SimAdapter") -> None:  # noqa: B027
        """Called after the hand-over. `sim` is for privileged methods only."""

    @abstractmethod
    def act(self, obs: Observation, reference_chunk: np.ndarray) -> np.ndarray: ...

    def learn(self, context: Any) -> dict[str, float]:  # pragma: no cover - trainers override
        raise NotImplementedError(f"method {self.name!r} does not train")
