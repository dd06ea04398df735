"""ViTaR's data collection as worker jobs: they run wherever the training context sends
them (harness.runtime.execution.jobs), on the run's simulator and base."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from harness.runtime.episode.branches import GroupSpec, base_chunks, collect_groups
from harness.runtime.episode.method_api import TrainContext
from harness.runtime.execution.jobs import Job, SimCost, WorkerContext
from methods.vitar.settings import ViTaRConfig

COLLECTION = 4  # the version of the group collection, part of the cache key (3: one base run
# per rollout, decision_states; 4: the scripted base's beliefs are the task's scene
# estimate, which each decision records)


@dataclass(frozen=True)
class BaseChunksJob(Job):
    """The base's chunks on one training seed (the dictionary is made from them)."""

    label: ClassVar[str] = "base chunks for the residual dictionary"

    task: str
    seed: int

    def run(self, ctx: WorkerContext) -> dict[str, Any]:
        with SimCost(ctx.sim) as cost:
            chunks = base_chunks(ctx.sim, ctx.task(self.task), ctx.base, self.seed,
                                 ctx.rollout)
        return {"seed": self.seed, "chunks": chunks, "sim_steps": cost.steps}


@dataclass(frozen=True)
class BranchGroupJob(Job):
    """The restored-state branch groups of one training rollout (one per decision point)."""

    label: ClassVar[str] = "restored-state branch groups"

    spec: GroupSpec

    def run(self, ctx: WorkerContext) -> dict[str, Any]:
        """{"groups": this rollout's groups, "sim_steps", "restores"}: the rollout that
        finds the decision points and every branch, counted at the simulator."""
        with SimCost(ctx.sim) as cost:
            groups = collect_groups(ctx.sim, ctx.task(self.spec.task), ctx.base, self.spec,
                                    ctx.rollout)
        return {"groups": groups, **cost.as_dict()}


def groups_cache(task: str, ctx: TrainContext, cfg: ViTaRConfig, residuals: np.ndarray
                 ) -> tuple[Path, str]:
    """Where one task's branch groups are cached, and the key (JSON) naming everything that
    made them: a second run with the same settings finds them there."""
    b = cfg.branches
    key = json.dumps({**ctx.identity(), "task": task, "collection": COLLECTION,
                      "n": [b.groups, b.held_out_groups],
                      "residuals": np.round(residuals, 12).tolist(),
                      "decisions": [b.decision_rule, b.decisions_per_episode],
                      "branches": [b.intervention_chunks, b.continuation_chunks,
                                   b.max_chunks]}, sort_keys=True)
    digest = hashlib.sha1(key.encode()).hexdigest()[:12]
    return ctx.cache_dir / f"branches_{task}_{digest}.json", key
