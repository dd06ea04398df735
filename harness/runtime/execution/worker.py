"""What runs inside an executor's worker: one simulator, one base and (for evaluation) one
method, built once from plain data, then jobs. Holds no tracking client: workers only
return results."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from threadpoolctl import threadpool_limits

from harness.kernel.catalog import BASES, METHODS
from harness.runtime.episode.protocol import seed_use
from harness.runtime.episode.rollout import RolloutConfig
from harness.runtime.episode.simulator import make_sim
from harness.runtime.execution.jobs import Job, WorkerContext


@dataclass(frozen=True)
class WorkerSpec:
    """Everything a worker needs, as plain data (it crosses process boundaries)."""

    sim: str
    control_hz: float = 20.0
    engine: dict[str, Any] = field(default_factory=dict)
    method: str | None = "reference"  # None: a worker for jobs that need no method
    method_config: dict[str, Any] = field(default_factory=dict)
    base: str = "scripted"
    base_config: dict[str, Any] = field(default_factory=dict)
    rollout: dict[str, Any] = field(default_factory=dict)
    realism: dict[str, Any] = field(default_factory=dict)  # a RealismProfile; {}: ideal robot


class Worker:
    def __init__(self, spec: WorkerSpec) -> None:
        # One BLAS thread per worker: workers are the parallelism, and episodes only do
        # small matrix work. OpenBLAS's default (a thread per core, spinning) made two
        # workers slower than one (measured: 5.1 vs 6.1 episodes/s on 2 cores).
        threadpool_limits(1)
        self.spec = spec
        method = METHODS.get(spec.method)(**spec.method_config) if spec.method else None
        self.ctx = WorkerContext(
            sim=make_sim(spec.sim, spec.control_hz, spec.engine, spec.realism),
            base=BASES.get(spec.base)(**spec.base_config), method=method,
            rollout=RolloutConfig(**spec.rollout), tasks={})

    def __call__(self, job: Job) -> Any:
        with seed_use(job.seed_use):
            return job.run(self.ctx)

    def close(self) -> None:
        self.ctx.base.close()
        self.ctx.sim.close()
