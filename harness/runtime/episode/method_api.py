"""The method API: a small interface in the manner of Stable-Baselines3's BaseAlgorithm.

A method sees the observation and the frozen base's chunk at each decision and returns the
chunk to execute. What it is told at the hand-over is the same for every method
(`EpisodeInfo`: task name, instruction, horizon); only a method that declares itself
`privileged` is also given the simulator, the task and the episode (`Privileged`) and raw
engine contacts in its observations, the way only a scripted expert could have them.

Methods that train implement `learn`; the harness calls it before the evaluation protocol,
on training seeds only, with a `TrainContext`: where to run rollouts in parallel (jobs), where
to keep what it makes, and callbacks to log through (methods never call the tracker).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from harness.kernel.chunk import ActionChunk
from harness.kernel.sim import SimAdapter
from harness.kernel.types import Observation
from harness.runtime.episode.fingerprint import rollout_code_fingerprint
from harness.tasks.base import Episode, Task


@dataclass(frozen=True)
class EpisodeInfo:
    """What every method is told at the hand-over (what a real robot's operator knows)."""

    task: str
    instruction: str
    horizon: int  # policy actions the episode may take


@dataclass(frozen=True)
class Privileged:
    """The world behind an episode: only for methods (and bases) that declare themselves
    privileged, i.e. scripted stand-ins that simulate what they would perceive."""

    task: Task
    episode: Episode
    sim: SimAdapter


class Method(ABC):
    name: str = "abstract"
    privileged: bool = False  # True only for methods that may read the true world state
    trains: bool = False
    settings: type | None = None  # its settings dataclass (the one it is registered with)
    # The smallest settings that still exercise learning end to end (the method
    # conformance test trains with them); {} for methods that do not train.
    smoke_settings: dict[str, Any] = {}
    # True for a policy that acts without a base (it reads only len(base_chunk)): its
    # trained models may stand as the frozen base of another method (`base=policy`).
    standalone: bool = False

    def __init__(self, **config: Any) -> None:
        if config and self.settings is None:
            raise TypeError(f"method {self.name!r} takes no settings, got {sorted(config)}")
        self.config = config

    def begin_episode(self, info: EpisodeInfo,  # noqa: B027 - optional hook
                      privileged: Privileged | None) -> None:
        """Called after the hand-over. `privileged` is None unless the method is."""

    @abstractmethod
    def act(self, obs: Observation, base_chunk: np.ndarray | ActionChunk
            ) -> np.ndarray | ActionChunk:
        """The (H, 7) chunk to execute, of which the rollout runs the first
        open_loop_steps. `base_chunk` reads like an array (len, rows, slices, np.asarray,
        `+ delta`); a scripted base's computes only the actions that are read, so a method
        that passes it on, or adds a residual to it, costs the base one rule per step."""

    def learn(self, context: "TrainContext") -> dict[str, Any]:  # pragma: no cover
        """Train on training seeds; return method-config updates (e.g. where the frozen
        models are) that every evaluation worker will be built with."""
        raise NotImplementedError(f"method {self.name!r} does not train")

    @classmethod
    def variant_of(cls, config: dict[str, Any]) -> str | None:
        """A name for settings that differ from the defaults (the `variant` tag when the
        user gives none), or None."""
        return None

    def frozen_parts(self) -> list[Any]:
        """What copies of this method in the same episode state may share, because nothing
        changes it after training (its loaded networks): a learned base's forks share
        these and deep-copy the rest (buffers, histories)."""
        return []


# A function that runs jobs (harness.runtime.execution.jobs.Job) on the run's workers and yields
# their results as they finish.
JobRunner = Callable[[Iterable[Any]], Iterator[Any]]


@dataclass
class TrainContext:
    """What the harness gives a method that learns (`Method.learn`): the run's setting,
    parallel rollouts on training seeds (`run`: jobs in, results out, in any order), where
    to keep what it makes, and the callbacks through which it logs."""

    sim: str
    engine: dict[str, Any]
    control_hz: float
    rollout: dict[str, Any]
    tasks: tuple[str, ...]
    seed: int  # the training seed: the training starts and (model_seed) the initialisation
    work_dir: Path  # this run's: trained models
    cache_dir: Path  # shared across runs: reusable datasets (branch groups)
    run: JobRunner
    workers: int = 1  # how many jobs `run` runs at once (a batch of fewer leaves some idle)
    base: str = "scripted"
    base_config: dict[str, Any] = field(default_factory=dict)  # its settings
    realism: dict[str, Any] = field(default_factory=dict)  # the run's realism profile
    log_metrics: Callable[[dict[str, float], int | None], None] = lambda m, step=None: None
    log_curve: Callable[[str, list[float]], None] = lambda name, values: None
    log_artifact: Callable[[Path, str | None], None] = lambda p, where=None: None
    # a dataset the method trains on (path, name, digest): an MLflow input of the run
    log_dataset: Callable[[Path, str, str], None] = lambda p, name, digest: None
    # a logged model (its artifact path in the run, the task it is for): a version of the
    # run's registered model for that task in the MLflow Model Registry
    register_model: Callable[[str, str], None] = lambda artifact_path, task: None

    def model_seed(self, own: int) -> int:
        """The seed of a model's initialisation and batches: the method's own `seed` setting
        offset by the training seed, so that each training seed also starts its models
        apart (training seed 0 keeps the setting's own)."""
        return int(own) + int(self.seed)

    def identity(self) -> dict[str, Any]:
        """What makes rollouts of this context reproducible: dataset cache keys use it."""
        return {"sim": self.sim, "engine": self.engine, "hz": self.control_hz,
                "rollout": self.rollout, "seed": self.seed, "base": self.base,
                "base_config": self.base_config, "realism": self.realism,
                "code": rollout_code_fingerprint()}
