"""`method=ppo_option` and `method=sac_residual`: direct RL over ViTaR's residual interface.

learn() per task: the base's chunks on the dictionary's training seeds give ViTaR's
residual dictionary (methods.vitar.dictionary, the same function ViTaR uses) and the
budget rule's branch length; then one RLTrainJob per task on the run's workers (a
DecisionEnv on the worker's simulator and base, over training seeds; SB3 within the
budget; one task per worker, as the imitation baselines train); the model (SB3 .zip) and
its interface (dictionary, limits) are saved in the run's work_dir, where every evaluation
worker loads them. act(): the same decision schedule as ViTaR (its detector, its events, its
intervention length); at a decision, the policy's deterministic action from x_i, put in
force for one intervention.
"""

from __future__ import annotations

import io
import json
import time
from abc import abstractmethod
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.base_class import BaseAlgorithm

from harness.kernel.catalog import METHODS
from harness.kernel.types import Observation
from harness.runtime.episode.branches import load_groups
from harness.runtime.episode.method_api import EpisodeInfo, Method, Privileged, TrainContext
from harness.runtime.episode.protocol import train_seed
from harness.runtime.episode.rollout import RolloutConfig
from harness.runtime.execution.jobs import Job, SimCost, WorkerContext
from methods.rl.env import DecisionEnv
from methods.rl.interface import (
    DecisionSchedule,
    OptionActions,
    ResidualActions,
    decision_vector,
    residual_limit,
)
from methods.rl.settings import PPOOptionConfig, RLConfig, SACResidualConfig, budget_rule
from methods.rl.training import EPISODE_WINDOW, deterministic_torch, train
from methods.settings import variant_name
from methods.vitar.dictionary import base_runs, safety_bounds, task_dictionary
from methods.vitar.jobs import groups_cache

# Training starts: train_seed(run seed, START_OFFSET + i), apart from ViTaR's dictionary
# seeds (0 ..) and group seeds (1000 ..); evaluation seeds are never training seeds.
START_OFFSET = 10_000


@dataclass(frozen=True)
class RLTrainJob(Job):
    """One task's model trained on a worker, on its simulator and base: a DecisionEnv over
    training seeds `starts`, SB3 within `budget` simulator steps. Returns the model (SB3
    .zip bytes), its curves, the steps spent, the training episodes and the seconds."""

    label: ClassVar[str] = "one task's RL training"
    kept: ClassVar[bool] = True  # a task's whole training: a resumed run reuses it

    method: str  # a registered RL baseline: its action mapping and model builder
    config: dict[str, Any]
    task: str
    residuals: list[list[float]]
    names: list[str]
    limit: list[float]
    bounds: list[list[float]]
    budget: int
    rule_steps: int
    base_episode_steps: float
    starts: list[int]

    def run(self, ctx: WorkerContext) -> dict[str, Any]:
        method = METHODS.get(self.method)(**self.config)
        deterministic_torch()
        t0 = time.perf_counter()
        actions = method.actions(np.array(self.residuals), np.array(self.limit), self.names)
        env = DecisionEnv(ctx.sim, ctx.task(self.task), ctx.base, actions, method.cfg.vitar,
                          np.array(self.bounds), self.starts, ctx.rollout,
                          method.cfg.unsafe_penalty)
        model = method.build(env)
        with SimCost(ctx.sim) as cost:
            curves = train(model, env, self.budget, method.log_interval())
        buf = io.BytesIO()
        model.save(buf)
        return {"task": self.task, "model": buf.getvalue(), "curves": curves,
                "sim_steps": env.sim_steps, "episodes": env.episodes,
                "simulated": cost.as_dict(), "gradient_steps": method.gradient_steps(model),
                "seconds": time.perf_counter() - t0}


class RLBaseline(Method):
    """What both baselines share; a subclass names its algorithm, its settings, its action
    mapping and how its model is built."""

    trains = True
    settings: type[RLConfig] = RLConfig
    algorithm: type[BaseAlgorithm]

    def __init__(self, model_dir: str | None = None, **config: Any) -> None:
        super().__init__(**config)
        self.cfg = self.settings.from_dict(config)
        self.model_dir = Path(model_dir) if model_dir else None
        self._loaded: dict[str, tuple[BaseAlgorithm, Any, np.ndarray]] = {}
        self.report: dict[str, Any] = {}
        self.choices: Counter[str] = Counter()  # what deployment chose, for diagnostics
        self._dictionary_steps: dict[str, int] = {}  # task: its base runs' control steps

    @classmethod
    def variant_of(cls, config: dict[str, Any]) -> str | None:
        return variant_name(cls.settings, config)

    # ------------------------------------------------------------------ per algorithm
    @abstractmethod
    def actions(self, residuals: np.ndarray, limit: np.ndarray, names: list[str]
                ) -> OptionActions | ResidualActions:
        """The action mapping over this task's dictionary and residual limit."""

    @abstractmethod
    def build(self, env: DecisionEnv) -> BaseAlgorithm:
        """The untrained model on `env`, seeded (the same seed: the same initialisation)."""

    def log_interval(self) -> int:
        """SB3's log_interval: PPO dumps (a curve point) after every update."""
        return 1

    @abstractmethod
    def gradient_steps(self, model: BaseAlgorithm) -> int:
        """The optimiser steps the trained model took (for the cost of training)."""

    # ================================================================== learning
    def learn(self, ctx: TrainContext) -> dict[str, Any]:
        rollout = RolloutConfig(**ctx.rollout)
        bounds = safety_bounds(rollout)
        t0 = time.perf_counter()
        jobs = [self._train_job(task, ctx, rollout, bounds) for task in ctx.tasks]
        # one task per worker; results in any order, handled in task order
        results = {r["task"]: r for r in ctx.run(jobs)}
        for job in jobs:
            self.report[job.task] = self._keep(job, results[job.task], ctx)
        self.report["timing"] = {"training_s": time.perf_counter() - t0}
        self.report["cost"] = {  # the dictionary's base runs, then the RL steps themselves
            "sim_steps": sum(self._dictionary_steps.values())
            + sum(r["simulated"]["sim_steps"] for r in results.values()),
            "restores": sum(r["simulated"]["restores"] for r in results.values()),
            "gradient_steps": sum(r["gradient_steps"] for r in results.values())}
        ctx.log_metrics({"time/training_s": self.report["timing"]["training_s"]}, None)
        return {"model_dir": str(ctx.work_dir)}

    def _train_job(self, task: str, ctx: TrainContext, rollout: RolloutConfig,
                   bounds: np.ndarray) -> RLTrainJob:
        """This task's dictionary, residual limit and budget (from the base's runs on the
        dictionary's training seeds), as a job that trains the model on a worker."""
        vitar = self.cfg.vitar
        runs = base_runs(task, ctx, vitar.training_episodes)
        self._dictionary_steps[task] = sum(r["sim_steps"] for r in runs)
        residuals, names = task_dictionary(vitar, runs, bounds, ctx.seed)
        episode_steps = float(np.mean([len(r["chunks"]) for r in runs]))
        rule = budget_rule(vitar, len(residuals), rollout.chunk_size, episode_steps)
        config = {**self.config, "seed": ctx.model_seed(self.cfg.seed)}
        return RLTrainJob(method=self.name, config=config, task=task,
                          residuals=residuals.tolist(), names=names,
                          limit=residual_limit(vitar, bounds).tolist(),
                          bounds=bounds.tolist(),
                          budget=rule if self.cfg.budget_steps is None else self.cfg.budget_steps,
                          rule_steps=rule, base_episode_steps=episode_steps,
                          starts=[train_seed(ctx.seed, START_OFFSET + i)
                                  for i in range(self.cfg.starts)])

    def _keep(self, job: RLTrainJob, result: dict[str, Any], ctx: TrainContext
              ) -> dict[str, Any]:
        """Save and log one task's trained model, its interface and curves; its report."""
        ctx.work_dir.mkdir(parents=True, exist_ok=True)
        path = ctx.work_dir / f"{job.task}.zip"
        path.write_bytes(result["model"])
        interface = ctx.work_dir / f"{job.task}.json"
        interface.write_text(json.dumps({"task": job.task, "names": job.names,
                                         "residuals": job.residuals, "limit": job.limit,
                                         "bounds": job.bounds}))
        for p in (path, interface):
            ctx.log_artifact(p, "models")
        ctx.register_model(f"models/{path.name}", job.task)
        for name, values in result["curves"].items():
            ctx.log_curve(f"train/{job.task}/{name}", values)

        eps = result["episodes"]
        report = {"residuals": job.names, "rule_steps": job.rule_steps,
                  "budget_steps": job.budget, "base_episode_steps": job.base_episode_steps,
                  "sim_steps": result["sim_steps"], "episodes": len(eps),
                  "decisions": sum(e["decisions"] for e in eps),
                  "train_seconds": result["seconds"],
                  "vitar_measured_steps": self._vitar_steps(job.task, ctx,
                                                            np.array(job.residuals))}
        if eps:
            last = eps[-EPISODE_WINDOW:]
            report["last_success_rate"] = float(np.mean([e["success"] for e in last]))
            report["last_unsafe_rate"] = float(np.mean([e["unsafe"] for e in last]))
        ctx.log_metrics({f"train/{job.task}/{k}": float(v) for k, v in report.items()
                         if isinstance(v, (int, float))}, None)
        return report

    def _vitar_steps(self, task: str, ctx: TrainContext, residuals: np.ndarray) -> int | None:
        """ViTaR's own branch steps for this task, if its groups are in the dataset cache
        (for the record beside the rule: the budget never depends on the cache)."""
        path, _ = groups_cache(task, ctx, self.cfg.vitar, residuals)
        if not path.exists():
            return None
        groups, _ = load_groups(path)
        return sum(b.steps for g in groups for b in g.branches)

    # ================================================================== deployment
    def loaded(self, task: str) -> tuple[BaseAlgorithm, Any, np.ndarray]:
        if task not in self._loaded:
            if self.model_dir is None:
                raise RuntimeError(f"{self.name} has no trained models: run learn() first "
                                   f"(harness run method={self.name} does)")
            saved = json.loads((self.model_dir / f"{task}.json").read_text())
            deterministic_torch()
            model = self.algorithm.load(self.model_dir / f"{task}.zip", device="cpu")
            actions = self.actions(np.array(saved["residuals"]), np.array(saved["limit"]),
                                   saved["names"])
            self._loaded[task] = (model, actions, np.array(saved["bounds"]))
        return self._loaded[task]

    def begin_episode(self, info: EpisodeInfo, privileged: Privileged | None) -> None:
        self._task, self._horizon = info.task, info.horizon
        self._schedule = DecisionSchedule(info.task, self.cfg.vitar)

    def act(self, obs: Observation, base_chunk: np.ndarray) -> np.ndarray:
        if self._schedule.due(lambda: obs.tactile.m):
            model, actions, bounds = self.loaded(self._task)
            x = decision_vector(obs, base_chunk, self._task, self._horizon, bounds,
                                self.cfg.vitar.use_m, self.cfg.vitar.use_scene)
            action, _ = model.predict(x, deterministic=True)
            self.choices[actions.describe(action)] += 1
            delta = actions.residual(action)
            if delta is not None:
                self._schedule.start(delta, len(base_chunk))
        return self._schedule.apply(base_chunk)


class PPOOption(RLBaseline):
    """PPO over {base} U R: Discrete(1 + K), k = dictionary option k at full scale."""

    name = "ppo_option"
    settings = PPOOptionConfig
    algorithm = PPO
    smoke_settings = {"budget_steps": 60, "n_steps": 4, "batch_size": 4, "n_epochs": 2,
                      "width": 16, "vitar": {"training_episodes": 2}}

    def actions(self, residuals: np.ndarray, limit: np.ndarray, names: list[str]
                ) -> OptionActions:
        return OptionActions(residuals, names)

    def gradient_steps(self, model: PPO) -> int:
        """SB3 counts epochs in _n_updates; each epoch is a pass of minibatches."""
        return int(model._n_updates) * -(-model.n_steps * model.n_envs // model.batch_size)

    def build(self, env: DecisionEnv) -> PPO:
        c = self.cfg
        return PPO("MlpPolicy", env, learning_rate=c.learning_rate, n_steps=c.n_steps,
                   batch_size=c.batch_size, n_epochs=c.n_epochs, gamma=c.gamma,
                   gae_lambda=c.gae_lambda, clip_range=c.clip_range, ent_coef=c.ent_coef,
                   policy_kwargs={"net_arch": [c.width] * c.depth},
                   stats_window_size=EPISODE_WINDOW, seed=c.seed, device="cpu", verbose=0)


class SACResidual(RLBaseline):
    """SAC over a bounded continuous residual, its mean action zero (the base) at the start."""

    name = "sac_residual"
    settings = SACResidualConfig
    algorithm = SAC
    smoke_settings = {"budget_steps": 60, "learning_starts": 2, "batch_size": 4,
                      "width": 16, "vitar": {"training_episodes": 2}}

    def log_interval(self) -> int:
        """Off-policy, SB3 dumps every log_interval episodes."""
        return self.cfg.log_interval

    def actions(self, residuals: np.ndarray, limit: np.ndarray, names: list[str]
                ) -> ResidualActions:
        return ResidualActions(limit)

    def gradient_steps(self, model: SAC) -> int:
        return int(model._n_updates)  # SB3's SAC counts its gradient steps there

    def build(self, env: DecisionEnv) -> SAC:
        c = self.cfg
        model = SAC("MlpPolicy", env, learning_rate=c.learning_rate, buffer_size=c.buffer_size,
                    learning_starts=c.learning_starts, batch_size=c.batch_size, tau=c.tau,
                    gamma=c.gamma, train_freq=1, gradient_steps=c.gradient_steps,
                    ent_coef=c.sb3_ent_coef(),
                    policy_kwargs={"net_arch": [c.width] * c.depth},
                    stats_window_size=EPISODE_WINDOW, seed=c.seed, device="cpu", verbose=0)
        # a zero mean layer: the deterministic action tanh(0) = 0 for every input, i.e.
        # the untrained policy is the base; gradients still reach the layer (through it)
        with torch.no_grad():
            model.actor.mu.weight.zero_()
            model.actor.mu.bias.zero_()
        return model
