"""ViTaR's residual interface as the RL baselines see it: when to decide, what an action
means, and the decision-time inputs. One definition for training (env.py) and deployment
(method.py), so the policy is trained on exactly the decisions it later makes.

- `DecisionSchedule`: ViTaR.act's timing. The contact-event detector (the same one, at the
  task's `decision_events`) sees every observation, also while a residual is in force; a
  decision is due at an event when no residual is in force; a residual lasts
  `intervention_chunks` chunks (one chunk of actions, each the base's action + d).
- `OptionActions` (PPO-option): Discrete(1 + K), 0 = the base, k = dictionary option k at
  full scale.
- `ResidualActions` (SAC-residual): Box(-1, 1, (7,)), a = d / limit with limit the largest
  per-coordinate size of ViTaR's residuals (residual_fraction x max scale x safety bound).
- `decision_vector`: ViTaR's x_i (methods/vitar/features.py), bounded for the space.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from gymnasium import spaces

from harness.kernel.types import Observation
from harness.runtime.episode.events import ContactEvents
from harness.tactile.descriptors import M_NAMES
from harness.tasks import TASKS
from harness.tasks.perception import estimate_size
from methods.vitar.dictionary import COORDINATES
from methods.vitar.features import state_vector
from methods.vitar.settings import ViTaRConfig

# x_i is not bounded by construction; measured on PyBullet its entries stay within +-6.
# The bound only gives the observation space finite limits (SB3 and gymnasium warn on
# infinite ones); a value beyond it would be clipped, never reached in practice.
OBS_LIMIT = 100.0
PROPRIO_DIM = 3 + 4 + 2  # ee position, ee quaternion, gripper opening and command


class DecisionSchedule:
    """When a decision is due and which residual is in force (ViTaR.act's rule)."""

    def __init__(self, task: str, cfg: ViTaRConfig,
                 decides_at: tuple[str, ...] | None = None) -> None:
        # "touching": ViTaR decides at every step (the rule before contact events)
        if cfg.branches.decision_rule == "contact_events":
            kinds = TASKS.get(task).decision_events if decides_at is None else decides_at
            self._events: ContactEvents | None = ContactEvents(decides_at=kinds)
        else:
            self._events = None
        self._chunks = cfg.branches.intervention_chunks
        self._pending, self._delta = 0, np.zeros(7)

    def due(self, m: np.ndarray | Callable[[], np.ndarray]) -> bool:
        """Feed the detector this observation's m (or a function reading it, read only if
        the detector needs it); True if a decision is due now."""
        event = self._events is None or self._events.update(m) is not None
        return event and self._pending == 0

    def start(self, delta: np.ndarray, chunk_size: int) -> None:
        """Put `delta` in force for the intervention, from this observation on."""
        self._delta = np.asarray(delta, dtype=float)
        self._pending = self._chunks * chunk_size

    def apply(self, base_chunk: np.ndarray) -> np.ndarray:
        """The chunk to execute: the base's, plus the residual while one is in force."""
        if self._pending > 0:
            self._pending -= 1
            return base_chunk + self._delta
        return base_chunk


class OptionActions:
    """PPO-option's actions: the base (0) or one dictionary option at full scale."""

    def __init__(self, residuals: np.ndarray, names: list[str] | None = None) -> None:
        self.residuals = np.asarray(residuals, dtype=float)
        self.names = ["base"] + list(names or [f"option{k}" for k in range(1, 1 + len(
            self.residuals))])
        self.space = spaces.Discrete(1 + len(self.residuals))

    def describe(self, action) -> str:
        """What `action` chooses, by name (for diagnostics)."""
        return self.names[int(np.asarray(action).reshape(-1)[0])]

    def residual(self, action) -> np.ndarray | None:
        """The residual d of `action`, or None for the base (no intervention)."""
        k = int(np.asarray(action).reshape(-1)[0])
        if not 0 <= k <= len(self.residuals):
            raise ValueError(f"option {k} is not one of 0 (base) .. {len(self.residuals)}")
        return None if k == 0 else self.residuals[k - 1].copy()


class ResidualActions:
    """SAC-residual's actions: a bounded continuous residual, a in [-1, 1]^7 -> a x limit.
    Every decision is an intervention; a = 0 adds exactly nothing to the base's actions."""

    def __init__(self, limit: np.ndarray) -> None:
        self.limit = np.asarray(limit, dtype=float)
        if self.limit.shape != (7,) or not np.all(self.limit > 0):
            raise ValueError(f"residual limit must be 7 positive numbers, got {self.limit}")
        self.space = spaces.Box(-1.0, 1.0, (7,), dtype=np.float32)

    def residual(self, action) -> np.ndarray:
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.shape != (7,) or not np.all(np.isfinite(a)):
            raise ValueError(f"a residual action is 7 finite numbers, got {action!r}")
        return np.clip(a, -1.0, 1.0) * self.limit

    def describe(self, action) -> str:
        """Its largest coordinate, signed, where it reaches a tenth of the limit, else
        "zero" (for diagnostics)."""
        a = np.clip(np.asarray(action, dtype=float).reshape(-1), -1.0, 1.0)
        j = int(np.argmax(np.abs(a)))
        return "zero" if abs(a[j]) < 0.1 else ("+" if a[j] > 0 else "-") + COORDINATES[j]


def residual_limit(cfg: ViTaRConfig, bounds: np.ndarray) -> np.ndarray:
    """Per coordinate, the largest size a ViTaR residual has: the shared fraction of the
    safety bound at the largest scale."""
    return cfg.residual_fraction * max(cfg.residual_scales) * np.asarray(bounds, dtype=float)


def decision_vector(obs: Observation, base_chunk: np.ndarray, task: str, horizon: int,
                    bounds: np.ndarray, use_m: bool, use_scene: bool) -> np.ndarray:
    """ViTaR's x_i for this observation and the base's chunk (float32)."""
    x = state_vector(obs.tactile.m, obs.proprio(), task, obs.step, horizon, base_chunk,
                     obs.robot.gripper_command, bounds, use_m,
                     obs.objects() if use_scene else None)
    return np.clip(x, -OBS_LIMIT, OBS_LIMIT)


def observation_space(task: str, bounds: np.ndarray, use_m: bool, use_scene: bool
                      ) -> spaces.Box:
    scene = np.zeros(estimate_size(TASKS.get(task)())) if use_scene else None
    dim = state_vector(np.zeros(len(M_NAMES)), np.zeros(PROPRIO_DIM), task, 0, 1,
                       np.zeros((1, 7)), 0.0, bounds, use_m, scene).size
    return spaces.Box(-OBS_LIMIT, OBS_LIMIT, (dim,), dtype=np.float32)
