"""The method API: a small interface in the manner of Stable-Baselines3's BaseAlgorithm.

A method sees the observation and the frozen reference's chunk at each decision and returns
the chunk to execute. Methods that train implement `learn`; the harness calls it before the
evaluation protocol, on training seeds only. Only privileged methods (the expert) may read
the simulator; everything else must work from the Observation alone.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from harness.types import Observation

if TYPE_CHECKING:
    from adapters.base import SimAdapter
    from harness.tasks.base import Episode, Task


@dataclass
class TrainContext:
    """What the harness gives a method that learns (`Method.learn`): where and how it may
    run rollouts (training seeds only), where to keep what it makes, and the callbacks
    through which it logs (methods never call the tracker themselves)."""

    sim: str
    engine: dict[str, Any]
    control_hz: float
    rollout: dict[str, Any]
    tasks: tuple[str, ...]
    seed: int
    work_dir: Path  # this run's: trained models
    cache_dir: Path  # shared across runs: reusable datasets (branch groups)
    executor: str = "processes"
    workers: int | None = None
    realism: dict[str, Any] = field(default_factory=dict)  # the run's realism profile
    log_metrics: Callable[[dict[str, float], int | None], None] = lambda m, step=None: None
    log_curve: Callable[[str, list[float]], None] = lambda name, values: None
    log_artifact: Callable[[Path, str | None], None] = lambda p, where=None: None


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

    def learn(self, context: TrainContext) -> dict[str, Any]:  # pragma: no cover - trainers
        """Train on training seeds; return method-config updates (e.g. where the frozen
        models are) that every evaluation worker will be built with."""
        raise NotImplementedError(f"method {self.name!r} does not train")
