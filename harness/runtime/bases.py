"""Frozen base policies: what every method adapts, injected into the rollout (`base=`).

The paper's base is a frozen OpenVLA-OFT: it sees the cameras, proprioception and the
instruction, and emits a chunk of H delta_ee actions. No 7B model runs on this CPU, so the
default base, `scripted`, is each task's contact-blind reference script (harness.tasks),
whose imperfect perception is simulated from the scene through seeded error. Another base
(a learned policy) is a class with the same three calls, and a line in BASES; `remote`
(harness.runtime.remote) is one served by another process, a real VLA behind HTTP.

A base sees the observation a real robot gives (no raw contacts). Only a base that declares
itself `privileged` is handed the world at the start of an episode, to simulate its
perception; it must not read contacts or the simulator afterwards.
"""

from __future__ import annotations

import copy
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np

from harness.kernel.registry import Registry
from harness.kernel.types import Observation
from harness.runtime.method import EpisodeInfo, Privileged
from harness.tasks.base import task_rng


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
    def act(self, obs: Observation) -> np.ndarray:
        """The (chunk_size, 7) chunk for this observation."""

    def fork(self, memo: dict[int, Any] | None = None) -> "BasePolicy":
        """An independent copy in the same state (restored-state branches continue the
        base from a decision point, once per branch). `memo` is a deepcopy memo shared with
        the episode record copied alongside, so what they share stays shared."""
        return copy.deepcopy(self, memo)

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release what it holds (a connection, a model)."""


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

    def act(self, obs: Observation) -> np.ndarray:
        return np.asarray(self._script.act(obs), dtype=float)


BASES = Registry("base")
BASES.register("scripted", "harness.runtime.bases:ScriptedReference",
               "harness.runtime.bases:ScriptedSettings")
# a base served over HTTP (a real VLA, or `harness serve-base`): harness.runtime.remote
BASES.register("remote", "harness.runtime.remote:RemoteBase",
               "harness.runtime.remote:RemoteSettings")
