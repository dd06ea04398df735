"""What runs inside an executor's worker: one adapter and one method, built once, then
episodes. Holds no tracking client: workers only return records."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from threadpoolctl import threadpool_limits

from adapters import ADAPTERS
from adapters.base import AdapterConfig
from harness.branches import (
    BranchGroupSpec,
    ReferenceChunksSpec,
    collect_group,
    reference_chunks,
)
from harness.realism import RealismProfile
from harness.rollout import RolloutConfig, run_episode
from harness.tasks import TASKS
from methods import METHODS


@dataclass(frozen=True)
class WorkerSpec:
    """Everything a worker needs, as plain data (it crosses process boundaries)."""

    sim: str
    control_hz: float = 20.0
    engine: dict[str, Any] = field(default_factory=dict)
    method: str = "reference"
    method_config: dict[str, Any] = field(default_factory=dict)
    rollout: dict[str, Any] = field(default_factory=dict)
    realism: dict[str, Any] = field(default_factory=dict)  # a RealismProfile; {}: ideal robot

    def adapter_config(self) -> AdapterConfig:
        return RealismProfile.from_dict(self.realism).adapter_config(self.control_hz,
                                                                    self.engine)


@dataclass(frozen=True)
class EpisodeSpec:
    task: str
    index: int
    seed: int


Job = EpisodeSpec | BranchGroupSpec | ReferenceChunksSpec


class EpisodeWorker:
    def __init__(self, spec: WorkerSpec) -> None:
        # One BLAS thread per worker: workers are the parallelism, and episodes only do
        # small matrix work. OpenBLAS's default (a thread per core, spinning) made two
        # workers slower than one (measured: 5.1 vs 6.1 episodes/s on 2 cores).
        threadpool_limits(1)
        self.spec = spec
        adapter_cls = ADAPTERS.get(spec.sim)
        self.sim = adapter_cls(spec.adapter_config())
        self.method = METHODS.get(spec.method)(**spec.method_config)
        self.rollout = RolloutConfig(**spec.rollout)
        self._tasks: dict[str, Any] = {}

    def _task(self, name: str):
        if name not in self._tasks:
            self._tasks[name] = TASKS.get(name)()
        return self._tasks[name]

    def __call__(self, job: Job) -> Any:
        """An episode (-> EpisodeRecord), a branch group (-> BranchGroup) or a reference
        run's chunks (-> {"seed", "chunks"})."""
        task = self._task(job.task)
        if isinstance(job, BranchGroupSpec):
            return collect_group(self.sim, task, job, self.rollout)
        if isinstance(job, ReferenceChunksSpec):
            return reference_chunks(self.sim, task, job, self.rollout)
        rec = run_episode(self.sim, task, self.method, job.seed, self.rollout)
        rec.index = job.index
        return rec

    def close(self) -> None:
        self.sim.close()
