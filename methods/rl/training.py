"""Training an SB3 model on a DecisionEnv within a simulator-step budget, reproducibly,
keeping its training curves.

- The budget is in simulator steps, not in SB3's timesteps (decisions): a callback stops
  learning at the first decision at which the environment has executed `budget` steps
  (the last, unfinished PPO rollout is not learned from: its steps are spent all the same).
- Curves are what SB3 itself logs at each dump (per PPO update; every `log_interval`
  episodes for SAC): losses, the mean return and success over the last episodes, and the
  simulator steps so far, captured by an output format instead of a file.
- Deterministic: one torch thread, deterministic kernels, SB3's seed (python, numpy,
  torch, the action space, the env's first reset).
"""

from __future__ import annotations

from collections import defaultdict
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import KVWriter, Logger

from methods.rl.env import DecisionEnv

EPISODE_WINDOW = 20  # episodes in SB3's rolling return / success means (stats_window_size)


def deterministic_torch() -> None:
    torch.use_deterministic_algorithms(True)
    torch.set_num_threads(1)  # one thread: bit-identical results and no oversubscription


class CurveWriter(KVWriter):
    """An SB3 output format that keeps every numeric value of every dump, per key."""

    def __init__(self) -> None:
        self.curves: dict[str, list[float]] = defaultdict(list)

    def write(self, key_values: dict[str, Any], key_excluded: dict[str, tuple[str, ...]],
              step: int = 0) -> None:
        for key, value in key_values.items():
            if key.startswith("time/") and key != "time/sim_steps":
                continue  # wall-clock figures: not a property of the model
            if isinstance(value, (int, float, np.integer, np.floating)):
                self.curves[key].append(float(value))

    def close(self) -> None:
        pass


class Budget(BaseCallback):
    """Stops learning once the environment has executed `budget` simulator steps, and
    logs the steps so far with every dump."""

    def __init__(self, env: DecisionEnv, budget: int) -> None:
        super().__init__()
        self.env, self.budget = env, int(budget)

    def _on_step(self) -> bool:
        self.logger.record("time/sim_steps", self.env.sim_steps)
        return self.env.sim_steps < self.budget


def train(model: BaseAlgorithm, env: DecisionEnv, budget: int, log_interval: int
          ) -> dict[str, list[float]]:
    """Learn until `budget` simulator steps are spent; the training curves, plus the
    per-episode return and success."""
    writer = CurveWriter()
    model.set_logger(Logger(None, [writer]))
    if budget > 0:
        # SB3's timesteps are decisions, at most one per simulator step: never the limit
        model.learn(total_timesteps=budget, callback=Budget(env, budget),
                    log_interval=log_interval)
        model.logger.dump(model.num_timesteps)  # the last update's losses, not yet dumped
    curves = dict(writer.curves)
    curves["episode/return"] = [e["return"] for e in env.episodes]
    curves["episode/success"] = [float(e["success"]) for e in env.episodes]
    return curves
