"""The two diagnostic protocols of the paper's Supplementary, on a trained ViTaR run, as
worker jobs plus the per-group figures they are read by (analysis/stability_figures.py and
analysis/multiscale_figures.py aggregate them).

- Stability (tab:sensitivity b): every branch of an analysed group repeated K times from
  the same restored state, repeat r under noise stream r and in its own random order.
- Multiscale (tab:multiscale_scaling): held-out decision states where RAM selects a
  residual; its direction u* is fixed and executed at each scale of A, each `repeats` times,
  beside the scale each scale model predicts from decision-time inputs.

Both use the run's collection settings (intervention, continuation, caps), base and
simulator, so a branch here is the same kind of rollout the groups of training were.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from harness.runtime.episode.branches import (
    BranchGroup,
    Decision,
    DecisionState,
    GroupSpec,
    decision_states,
    repeat_group,
)
from harness.runtime.execution.jobs import Job, WorkerContext
from methods.vitar.features import decision_vector
from methods.vitar.policy import TaskPolicy
from methods.vitar.settings import ViTaRConfig
from methods.vitar.targets import BASE, group_targets, scores
from methods.vitar.train import restore_tolerance

MULTISCALE_SEED_OFFSET = 30_000  # states' rollouts: apart from every training collection
SCALES = (0.25, 0.5, 0.75, 1.0)  # the paper's evaluated set A


# ---------------------------------------------------------------- stability
@dataclass(frozen=True)
class RepeatedGroupJob(Job):
    """One recorded group's branches, `repeats` times."""

    label: ClassVar[str] = "repeated branch groups"

    spec: GroupSpec
    decision: Decision
    index: int
    repeats: int

    def run(self, ctx: WorkerContext) -> list[BranchGroup]:
        return repeat_group(ctx.sim, ctx.task(self.spec.task), ctx.base, self.spec,
                            ctx.rollout, self.decision, self.index, self.repeats)


def repeat_figures(repeats: list[BranchGroup], cfg: ViTaRConfig) -> dict[str, Any]:
    """A group's repeats read as EGM reads a group: scores q, dq = q - q(base) and the
    labels from the margin delta, per repeat (residuals only: the base's dq is 0)."""
    targets = [group_targets(g, cfg.score, restore_tolerance(cfg)) for g in repeats]
    return {"task": repeats[0].task, "index": repeats[0].index, "seed": repeats[0].seed,
            "q": [t.q[1:].tolist() for t in targets],
            "dq": [t.dq[1:].tolist() for t in targets],
            "labels": [t.label[1:].tolist() for t in targets],
            "identical": all(g.branches == repeats[0].branches for g in repeats[1:])}


# ---------------------------------------------------------------- multiscale
@dataclass
class ScaleState:
    """One decision state of the multiscale protocol."""

    task: str
    seed: int
    index: int
    event: str
    choice: int  # the selector's choice (0: the base, and nothing was run)
    alphas: dict[str, float]  # each scale model's prediction for u*
    repeats: list[BranchGroup]  # per repeat: one branch per scale of A, in A's order

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["repeats"] = [g.to_dict() for g in self.repeats]
        return d


@dataclass(frozen=True)
class ScaleStatesJob(Job):
    """The decision points of one held-out rollout: RAM's choice at each, and for a
    residual, its direction at every scale of A (each repeated)."""

    label: ClassVar[str] = "multiscale decision states"

    spec: GroupSpec  # the rollout (its residuals are unused: the policy has its own)
    models: tuple[tuple[str, str], ...]  # (name, policy file); the first one chooses u*
    scales: tuple[float, ...] = SCALES
    repeats: int = 3

    def run(self, ctx: WorkerContext) -> list[ScaleState]:
        task = ctx.task(self.spec.task)
        policies = {name: TaskPolicy.load(Path(path)) for name, path in self.models}
        chooser = policies[self.models[0][0]]
        out = []
        states = decision_states(ctx.sim, task, ctx.base, self.spec, ctx.rollout)
        try:
            for j, state in enumerate(states):
                out.append(self._state(state, self.spec.index * self.spec.decisions + j,
                                       task.name, policies, chooser))
        finally:
            states.close()
        return out

    def _state(self, state: DecisionState, index: int, task: str,
               policies: dict[str, TaskPolicy], chooser: TaskPolicy) -> ScaleState:
        with state:
            d = state.decision
            choice, _ = chooser.choose(decision_vector(d, task, chooser.bounds,
                                                       chooser.cfg.use_m,
                                                       chooser.cfg.use_scene))
            alphas: dict[str, float] = {}
            repeats: list[BranchGroup] = []
            if choice != BASE:
                z = np.array(d.z)
                for name, p in policies.items():  # the same u*, each model's scale
                    x = decision_vector(d, task, p.bounds, p.cfg.use_m, p.cfg.use_scene)
                    alphas[name] = p.gain(x, choice, lambda z=z: z)
                u = chooser.residuals[choice - 1]
                repeats = state.repeated([a * u for a in self.scales], self.repeats,
                                         "multiscale", index)
        return ScaleState(task, self.spec.seed, index, d.event, int(choice), alphas, repeats)


def scale_figures(state: ScaleState, cfg: ViTaRConfig) -> dict[str, Any]:
    """Per scale of A: the branch score q (the run's weights), success and unsafe, each
    (repeats,); plus the state's predictions."""
    tol = restore_tolerance(cfg)
    return {"task": state.task, "seed": state.seed, "index": state.index,
            "event": state.event, "choice": state.choice, "alphas": state.alphas,
            "q": [scores(g, cfg.score, tol).tolist() for g in state.repeats],
            "success": [[float(b.success) for b in g.branches] for g in state.repeats],
            "unsafe": [[float(b.unsafe) for b in g.branches] for g in state.repeats]}
