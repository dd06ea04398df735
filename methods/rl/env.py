"""A Gymnasium environment over ViTaR's decision points, for one task.

An episode is the run's episode (harness.runtime.episode.rollout's loop: observe, the base's chunk,
the chunk to execute, per-action clipping and safety checks through `execute`), paused at
each decision point ViTaR would decide at (interface.DecisionSchedule):

- reset(seed) starts an episode on a training seed drawn from `starts` by the env's own
  generator (so the same reset seed gives the same start) and runs the base to the first
  decision point; the observation is ViTaR's x_i there.
- step(action) puts the action's residual in force for one intervention (the base's actions
  + d for intervention_chunks chunks; the base alone for PPO's option 0), then runs the
  base to the next decision point or the episode's end.
- Reward at the end only: +1 for success, -unsafe_penalty for an early stop or a safety
  stop, 0 at the horizon. Every end is `terminated`: the horizon is the task's own end of an
  episode (a failure), and the elapsed fraction of it is part of the observation, so it
  is not a time-limit truncation of a longer task. Never `truncated`.
- An episode that ends before any decision point (possible when a task decides at no
  event of its run) is still one transition: reset returns its final state, and the first
  step ends it with its reward, the action without effect (info "decided": False).

One task per environment, one model per task, as ViTaR trains one model set per task (the
instruction's embedding in x_i names the task all the same).
"""

from __future__ import annotations

from collections.abc import Generator, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from harness.kernel.chunk import as_chunk
from harness.kernel.sim import SimAdapter
from harness.runtime.episode.base_api import BasePolicy
from harness.runtime.episode.protocol import EVAL_SEED_BASE, is_eval_seed
from harness.runtime.episode.rollout import Progress, RolloutConfig, execute, observe, start_episode
from harness.tasks.base import Task
from methods.rl.interface import (
    DecisionSchedule,
    OptionActions,
    ResidualActions,
    decision_vector,
    observation_space,
)
from methods.vitar.settings import ViTaRConfig

Actions = OptionActions | ResidualActions


def reward_of(stop_reason: str, unsafe_penalty: float) -> float:
    """+1 for success, -penalty for any stop but success and the horizon, else 0."""
    if stop_reason == "success":
        return 1.0
    return 0.0 if stop_reason == "horizon" else -float(unsafe_penalty)


class DecisionEnv(gym.Env):
    metadata = {"render_modes": []}

    def __init__(self, sim: SimAdapter, task: Task, base: BasePolicy, actions: Actions,
                 cfg: ViTaRConfig, bounds: np.ndarray, starts: Sequence[int],
                 rollout: RolloutConfig | None = None, unsafe_penalty: float = 0.5,
                 decides_at: tuple[str, ...] | None = None) -> None:
        if not len(starts):
            raise ValueError("DecisionEnv needs at least one training seed to start from")
        self._check_training(starts)
        self.sim, self.task, self.base, self.actions = sim, task, base, actions
        self.cfg, self.bounds = cfg, np.asarray(bounds, dtype=float)
        self.starts = tuple(int(s) for s in starts)
        self.rollout = rollout or RolloutConfig()
        self.unsafe_penalty = float(unsafe_penalty)
        self.decides_at = decides_at  # None: the task's decision_events
        self.action_space = actions.space
        self.observation_space = observation_space(task.name, self.bounds, cfg.use_m,
                                                   cfg.use_scene)
        self.sim_steps = 0  # every simulator step executed, over all episodes (the budget)
        self.episodes: list[dict[str, Any]] = []  # one record per finished episode
        self._episode: Generator | None = None
        self._ended: str | None = None  # set when the episode ended before a decision
        self._start = -1

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """A new episode; options={"start": s} starts on training seed s instead of a draw."""
        super().reset(seed=seed)
        start = (options or {}).get("start")
        if start is not None:
            self._check_training([start])
        self._start = int(start if start is not None
                          else self.starts[int(self.np_random.integers(len(self.starts)))])
        self._decisions = 0
        self._episode = self._run(self._start)
        x, ended = self._advance(None)
        self._ended = ended
        return x, {"start": self._start, "decided": ended is None}

    def step(self, action) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._episode is None:
            raise RuntimeError("no episode is running: call reset() first")
        before = self.sim_steps
        if self._ended is not None:  # no decision point in this episode: the action is moot
            x, stop, decided = self._final.copy(), self._ended, False
        else:
            x, stop = self._advance(self.actions.residual(action))
            decided = True
            self._decisions += 1
        info = {"start": self._start, "decided": decided, "sim_steps": self.sim_steps - before}
        if stop is None:
            return x, 0.0, False, False, info
        reward = reward_of(stop, self.unsafe_penalty)
        self._record(stop, reward)
        self._episode = None
        # "is_success": SB3 logs its rolling mean as rollout/success_rate
        info.update(stop_reason=stop, is_success=stop == "success")
        return x, reward, True, False, info

    @staticmethod
    def _check_training(seeds) -> None:
        bad = [int(s) for s in seeds if is_eval_seed(int(s))]
        if bad:
            raise ValueError(f"DecisionEnv learns on training seeds only; {bad[:3]} are "
                             f"evaluation seeds (>= {EVAL_SEED_BASE})")

    # ------------------------------------------------------------------ the episode
    def _advance(self, delta: np.ndarray | None) -> tuple[np.ndarray, str | None]:
        """Run to the next decision point (its x, None) or the end (the final x, reason)."""
        assert self._episode is not None
        try:
            return self._episode.send(delta), None
        except StopIteration as end:
            self._final, reason = end.value
            return self._final.copy(), reason

    def _run(self, start: int) -> Generator[np.ndarray, np.ndarray | None,
                                            tuple[np.ndarray, str]]:
        """The episode on training seed `start`, yielding x at each decision point and
        receiving the residual to put in force (None: the base)."""
        task, cfg = self.task, self.rollout
        ep = start_episode(self.sim, task, self.base, start, cfg)
        schedule = DecisionSchedule(task.name, self.cfg, self.decides_at)
        progress, stop = Progress(), None
        while progress.steps < task.horizon and stop is None:
            obs = observe(self.sim, task, ep)
            chunk = as_chunk(self.base.act(obs))  # lazy: read whole only at decisions
            if schedule.due(lambda o=obs: o.tactile.m):  # read only if needed
                delta = yield self._vector(obs, chunk)
                if delta is not None:
                    schedule.start(delta, len(chunk))
            for action in schedule.apply(chunk)[:cfg.open_loop_steps]:
                before = progress.steps
                stop = execute(self.sim, task, ep, action, cfg, progress)
                self.sim_steps += progress.steps - before
                if stop is not None or progress.steps >= task.horizon:
                    break
        obs = observe(self.sim, task, ep)  # the final state, as an observation like any
        return self._vector(obs, np.asarray(self.base.act(obs), dtype=float)), stop or "horizon"

    def _vector(self, obs, chunk: np.ndarray) -> np.ndarray:
        return decision_vector(obs, chunk, self.task.name, self.task.horizon, self.bounds,
                               self.cfg.use_m, self.cfg.use_scene)

    def _record(self, stop: str, reward: float) -> None:
        self.episodes.append({"start": self._start, "stop_reason": stop, "return": reward,
                              "success": stop == "success",
                              "unsafe": stop not in ("success", "horizon"),
                              "decisions": self._decisions, "sim_steps": self.sim_steps})
