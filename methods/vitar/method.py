"""`method=vitar`: learn (dictionary -> branch groups -> EGM -> RAM, frozen), then deploy.

learn() per task: the reference's chunks on training seeds fix the residual dictionary;
branch groups on other training seeds (reused from the cache when the same ones exist);
EGM and RAM trained on the first `groups`, diagnostics on the held-out rest; the frozen
policy saved where every evaluation worker loads it. act(): decides at the contact events
the groups were collected at, from decision-time observations only; a selected residual is
added, scaled, to every action of one chunk.
"""

from __future__ import annotations

import json
import time
from collections import Counter
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from harness.kernel.types import Observation
from harness.runtime.episode.branches import GroupSpec, load_groups, save_groups
from harness.runtime.episode.events import ContactEvents
from harness.runtime.episode.method_api import EpisodeInfo, Method, Privileged, TrainContext
from harness.runtime.episode.protocol import train_seed
from harness.runtime.episode.rollout import RolloutConfig
from harness.tasks import TASKS
from methods.mlflow_models import save_mlflow_model
from methods.settings import variant_name
from methods.vitar import diagnostics
from methods.vitar.dictionary import base_runs, safety_bounds, task_dictionary
from methods.vitar.features import state_vector
from methods.vitar.jobs import BranchGroupJob, groups_cache
from methods.vitar.policy import TaskPolicy, fit_policy
from methods.vitar.settings import ViTaRConfig
from methods.vitar.targets import BASE
from methods.vitar.train import GRADIENT_STEPS, evidence, task_data

GROUP_SEED_OFFSET = 1000  # group seeds start here, apart from the dictionary's seeds
HELD_OUT_ROLLOUTS = 500  # held-out groups' rollouts start here, apart from the training ones
MAX_ROLLOUTS = 500  # per part: a task whose base run has no decision point stops here


def branch_diagnostics(policy: TaskPolicy, groups: list) -> dict[str, Any]:
    """A trained policy read against branch groups (held-out ones, or its own): EGM's orderings, the
    selector's agreement and choices, the branch oracle and the groups' decision events."""
    data = task_data(groups, policy.residuals, policy.bounds, policy.cfg)
    ev = evidence(policy.egm, data.x, data.candidates)
    choices = np.array([policy.choose(x.numpy())[0] for x in data.x])
    return {**diagnostics.summarise(ev.effects, ev.gate, choices, data.targets),
            **diagnostics.chosen(groups, choices), **diagnostics.oracle(groups),
            "events": dict(Counter(g.decision.event for g in groups))}


class ViTaR(Method):
    name = "vitar"
    trains = True
    settings = ViTaRConfig
    smoke_settings = {"training_episodes": 2, "branches": {"groups": 3, "held_out_groups": 1},
                      "train": {"epochs": 5}}

    def __init__(self, model_dir: str | None = None, **config: Any) -> None:
        super().__init__(**config)
        self.cfg = ViTaRConfig.from_dict(config)
        self.model_dir = Path(model_dir) if model_dir else None
        self._policies: dict[str, TaskPolicy] = {}
        self.report: dict[str, Any] = {}
        # what learn() cost: control steps simulated, restores, optimiser steps
        self.cost = {"sim_steps": 0, "restores": 0, "gradient_steps": 0}

    @classmethod
    def variant_of(cls, config: dict[str, Any]) -> str | None:
        """A name for the settings that differ from the paper's defaults (the `variant`
        tag when the user gives none), e.g. 'ram=two_stage,use_z=False'."""
        return variant_name(ViTaRConfig, config)

    # ================================================================== learning
    def learn(self, ctx: TrainContext) -> dict[str, Any]:
        bounds = safety_bounds(RolloutConfig(**ctx.rollout))
        timing = {"collection_s": 0.0, "training_s": 0.0}
        for task in ctx.tasks:
            t0 = time.perf_counter()
            residuals, names = self._dictionary(task, ctx, bounds)
            train, held = self._groups(task, ctx, residuals, names)
            timing["collection_s"] += time.perf_counter() - t0
            t0 = time.perf_counter()
            self.report[task] = self._train_task(task, ctx, train, held, residuals, names,
                                                bounds)
            timing["training_s"] += time.perf_counter() - t0
        self.report["timing"] = timing
        self.report["cost"] = self.cost
        ctx.log_metrics({f"time/{k}": v for k, v in timing.items()}, None)
        return {"model_dir": str(ctx.work_dir)}

    def _dictionary(self, task: str, ctx: TrainContext, bounds: np.ndarray
                    ) -> tuple[np.ndarray, list[str]]:
        runs = ([] if self.cfg.option_set == "random"
                else base_runs(task, ctx, self.cfg.training_episodes))
        self.cost["sim_steps"] += sum(r["sim_steps"] for r in runs)
        return task_dictionary(self.cfg, runs, bounds, ctx.seed)

    def _groups(self, task: str, ctx: TrainContext, residuals: np.ndarray, names: list[str]
                ) -> tuple[list, list]:
        """Training groups from training rollouts 0, 1, ..., held-out groups from rollouts
        HELD_OUT_ROLLOUTS, ... (never the same rollout), each rollout giving up to
        decisions_per_episode groups; rollouts are added until each part is full."""
        b = self.cfg.branches
        path, key = groups_cache(task, ctx, self.cfg, residuals)
        if path.exists():  # the same groups exist: reuse them (and log which ones)
            groups, meta = load_groups(path)
            ctx.log_artifact(path, "branch_groups")
            for k in ("sim_steps", "restores"):  # what the cached groups cost to make
                self.cost[k] += meta.get(k, 0)
            return groups[:meta["train_groups"]], groups[meta["train_groups"]:]
        seeds: list[int] = []
        spent = {"sim_steps": 0, "restores": 0}  # every rollout run, used or not
        train = self._collect(task, ctx, residuals, 0, b.groups, seeds, spent)
        held = self._collect(task, ctx, residuals, HELD_OUT_ROLLOUTS, b.held_out_groups, seeds,
                             spent)
        for k, v in spent.items():
            self.cost[k] += v
        save_groups(train + held, path, {"key": json.loads(key), "names": names,
                                         "train_groups": len(train), "seeds": seeds,
                                         **spent})
        ctx.log_artifact(path, "branch_groups")
        return train, held

    def _collect(self, task: str, ctx: TrainContext, residuals: np.ndarray, first: int,
                 wanted: int, seeds: list[int], spent: dict[str, int]) -> list:
        """`wanted` groups from rollouts first, first + 1, ... in order (a rollout with
        fewer decision points than asked gives fewer groups: more rollouts follow, in
        rounds of as many as the groups still missing need).

        A round's last wave can leave workers idle; they run the rollouts that come next
        instead. Those are used only if a later round asks for them, so the groups, and
        the seeds recorded, are the ones the rounds alone would give."""
        b = self.cfg.branches
        per, found, nxt, end = b.decisions_per_episode, [], first, first + MAX_ROLLOUTS
        ran: dict[int, list] = {}  # rollout -> its groups, for those run so far

        def seed_of(r: int) -> int:
            return train_seed(ctx.seed, GROUP_SEED_OFFSET + r)

        def job(r: int) -> BranchGroupJob:
            return BranchGroupJob(GroupSpec(task, r, seed_of(r), tuple(map(tuple, residuals)),
                                            b.intervention_chunks, b.continuation_chunks,
                                            b.max_chunks, per, b.decision_rule))

        while len(found) < wanted and nxt < end:
            n = -(-(wanted - len(found)) // per)
            missing = [r for r in range(nxt, nxt + n) if r not in ran]
            if missing:
                idle = -len(missing) % max(1, ctx.workers)
                ahead = [r for r in range(nxt + n, nxt + n + idle) if r < end and r not in ran]
                batch = missing + ahead
                ran.update({r: [] for r in batch})
                for result in ctx.run([job(r) for r in batch]):
                    spent["sim_steps"] += result["sim_steps"]
                    spent["restores"] += result["restores"]
                    for g in result["groups"]:
                        ran[g.index // per].append(g)
            seeds += [seed_of(r) for r in range(nxt, nxt + n)]
            found += sorted((g for r in range(nxt, nxt + n) for g in ran[r]),
                            key=lambda g: g.index)
            nxt += n
        return found[:wanted]

    def _train_task(self, task: str, ctx: TrainContext, train: list, held: list,
                    residuals: np.ndarray, names: list[str], bounds: np.ndarray
                    ) -> dict[str, Any]:
        cfg = replace(self.cfg, train=replace(self.cfg.train,
                                              seed=ctx.model_seed(self.cfg.train.seed)))
        steps_before = GRADIENT_STEPS[0]
        policy, egm_curve, ram = fit_policy(train, residuals, names, bounds, cfg)
        self.cost["gradient_steps"] += GRADIENT_STEPS[0] - steps_before
        path = policy.save(ctx.work_dir / f"{task}.pt")
        ctx.log_artifact(path, "models")
        ctx.register_model(f"models/{path.name}", task)
        modules = (("egm", policy.egm), ("selector", ram.selector), ("scale", ram.scale))
        for label, module in modules:
            if module is not None:
                ctx.log_artifact(save_mlflow_model(module, ctx.work_dir / "mlflow" / task /
                                                   label), f"models/{task}/{label}")
        ctx.log_curve(f"train/{task}/egm_loss", egm_curve)
        for name, curve in ram.curves.items():
            ctx.log_curve(f"train/{task}/ram_{name}_loss", curve)
        report = {"residuals": names, "train_groups": len(train)}
        for label, part in (("train", train), ("held_out", held)):
            if part:
                report[label] = branch_diagnostics(policy, part)
                ctx.log_metrics({f"diag/{task}/{label}/{k}": v for k, v in report[label].items()
                                 if isinstance(v, float)}, None)
        return report

    # ================================================================== deployment
    def _policy(self, task: str) -> TaskPolicy:
        if task not in self._policies:
            if self.model_dir is None:
                raise RuntimeError("vitar has no trained models: run learn() first "
                                   "(harness run method=vitar does)")
            self._policies[task] = TaskPolicy.load(self.model_dir / f"{task}.pt")
        return self._policies[task]

    def begin_episode(self, info: EpisodeInfo, privileged: Privileged | None) -> None:
        self._task, self._horizon = info.task, info.horizon
        self._pending, self._delta = 0, np.zeros(7)
        # the contact events the branch groups were collected at (one detector for both);
        # None: the "touching" rule, which decides at every step
        self._events = (ContactEvents(decides_at=TASKS.get(info.task).decision_events)
                        if self.cfg.branches.decision_rule == "contact_events" else None)

    def act(self, obs: Observation, base_chunk: np.ndarray) -> np.ndarray:
        # the detector sees every observation, also while a residual is in force
        decides = self._events is None or self._events.update(lambda: obs.tactile.m) is not None
        if self._pending > 0:  # the chosen residual lasts its whole chunk
            self._pending -= 1
            return base_chunk + self._delta
        if not decides:  # not a decision point: the base's chunk as it is
            return base_chunk
        policy = self._policy(self._task)
        x = state_vector(obs.tactile.m, obs.proprio(), self._task, obs.step, self._horizon,
                         base_chunk, obs.robot.gripper_command, policy.bounds, self.cfg.use_m,
                         obs.objects() if self.cfg.use_scene else None)
        choice, _ = policy.choose(x)
        if choice == BASE:
            return base_chunk
        alpha = policy.gain(x, choice, lambda: obs.tactile.z)
        self._delta = alpha * policy.residuals[choice - 1]
        self._pending = self.cfg.branches.intervention_chunks * len(base_chunk) - 1
        return base_chunk + self._delta
