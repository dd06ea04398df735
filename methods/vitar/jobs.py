"""ViTaR's data collection as worker jobs: they run wherever the training context sends
them (harness.runtime.jobs), on the run's simulator and base."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from harness.runtime.branches import BranchGroup, GroupSpec, base_chunks, collect_groups
from harness.runtime.jobs import Job, WorkerContext


@dataclass(frozen=True)
class BaseChunksJob(Job):
    """The base's chunks on one training seed (the dictionary is made from them)."""

    task: str
    seed: int

    def run(self, ctx: WorkerContext) -> dict[str, Any]:
        chunks = base_chunks(ctx.sim, ctx.task(self.task), ctx.base, self.seed, ctx.rollout)
        return {"seed": self.seed, "chunks": chunks}


@dataclass(frozen=True)
class BranchGroupJob(Job):
    """The restored-state branch groups of one training rollout (one per decision point)."""

    spec: GroupSpec

    def run(self, ctx: WorkerContext) -> list[BranchGroup]:
        return collect_groups(ctx.sim, ctx.task(self.spec.task), ctx.base, self.spec,
                              ctx.rollout)
