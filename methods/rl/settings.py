"""Settings of the direct-RL baselines (`method=ppo_option`, `method=sac_residual`) and the
budget rule that matches their interaction to ViTaR's branch collection.

The residual interface is not theirs to choose: `vitar` holds the ViTaR settings this
baseline is matched to (dictionary size and fraction, scales, option set, intervention
length, decision rule and inputs), and the budget rule reads ViTaR's collection size from
the same place. Override both sides alike (`method.vitar.residual_fraction=0.5` here,
`method.residual_fraction=0.5` for ViTaR).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields
from typing import Any

from methods.vitar.settings import ViTaRConfig


@dataclass(frozen=True)
class RLConfig:
    # Simulator steps of interaction per task (every step the environment executes, the
    # base's own included). None: ViTaR's branch collection by the rule (budget_rule);
    # 0: no training, the initialisation is saved (the untrained control).
    budget_steps: int | None = None
    unsafe_penalty: float = 0.5  # reward -penalty for an early stop or a safety stop
    seed: int = 0
    learning_rate: float = 3e-4
    width: int = 64  # hidden units per layer of every network
    depth: int = 2  # hidden layers
    gamma: float = 0.99
    # Training starts are drawn from training seeds train_seed(run seed, START_OFFSET + i),
    # i < starts: apart from ViTaR's dictionary and group seeds.
    starts: int = 20_000
    vitar: ViTaRConfig = field(default_factory=ViTaRConfig)

    def __post_init__(self) -> None:
        if isinstance(self.vitar, dict):  # given as plain data (a config file, asdict)
            object.__setattr__(self, "vitar", ViTaRConfig.from_dict(self.vitar))
        if self.budget_steps is not None and self.budget_steps < 0:
            raise ValueError(f"{self.label} budget_steps must be >= 0 or null (the rule), got "
                             f"{self.budget_steps}")
        for name in ("width", "depth", "starts"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{self.label} {name} must be >= 1, got {getattr(self, name)}")
        if self.unsafe_penalty < 0:
            raise ValueError(f"{self.label} unsafe_penalty must be >= 0, got "
                             f"{self.unsafe_penalty}")
        if not self.learning_rate > 0:
            raise ValueError(f"{self.label} learning_rate must be > 0, got {self.learning_rate}")
        if not 0 < self.gamma <= 1:
            raise ValueError(f"{self.label} gamma must be in (0, 1], got {self.gamma}")

    label = "rl"

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "RLConfig":
        """Strict: an unknown key fails with the valid ones."""
        valid = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - valid)
        if unknown:
            raise ValueError(f"unknown {cls.label} setting(s) {unknown}; valid: {sorted(valid)}")
        return cls(**d)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["vitar"] = self.vitar.to_dict()
        return d


@dataclass(frozen=True)
class PPOOptionConfig(RLConfig):
    """SB3 PPO over Discrete(1 + K). Rollouts of n_steps decisions: the default budget
    gives a few hundred decisions per task, so small rollouts, for more than a few updates."""

    n_steps: int = 64
    batch_size: int = 32
    n_epochs: int = 10
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.01

    label = "ppo_option"

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("n_steps", "batch_size", "n_epochs"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"ppo_option {name} must be >= 1, got {getattr(self, name)}")
        if self.n_steps < 2:  # SB3 normalises advantages over the rollout
            raise ValueError(f"ppo_option n_steps must be >= 2, got {self.n_steps}")


@dataclass(frozen=True)
class SACResidualConfig(RLConfig):
    """SB3 SAC over a bounded 7D residual; the policy's mean starts at zero (the base)."""

    buffer_size: int = 100_000
    batch_size: int = 64
    learning_starts: int = 100  # decisions with uniform random residuals before learning
    tau: float = 0.005
    gradient_steps: int = 1  # per decision
    # SB3's entropy coefficient: "auto_<init>" learned from <init>, or a fixed number.
    # Learned from 0.1, not SB3's 1.0: the reward is at most 1 per episode, and a bonus of
    # 1 x the entropy of a 7D action swamped it for the few hundred updates a budget allows.
    ent_coef: str = "auto_0.1"
    log_interval: int = 10  # episodes per logged point of the training curves

    label = "sac_residual"

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("buffer_size", "batch_size", "gradient_steps", "log_interval"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"sac_residual {name} must be >= 1, got {getattr(self, name)}")
        if self.learning_starts < 0:
            raise ValueError(f"sac_residual learning_starts must be >= 0, got "
                             f"{self.learning_starts}")
        if not 0 < self.tau <= 1:
            raise ValueError(f"sac_residual tau must be in (0, 1], got {self.tau}")
        value = str(self.ent_coef)
        learned = value == "auto" or value.startswith("auto_")
        try:
            number = float(value.removeprefix("auto_")) if value != "auto" else 1.0
        except ValueError:
            number = -1.0
        if not number > 0:
            raise ValueError(f"sac_residual ent_coef must be 'auto', 'auto_<init>' or a number, "
                             f"each > 0, got {self.ent_coef!r}")
        object.__setattr__(self, "ent_coef", value if learned else str(number))

    def sb3_ent_coef(self) -> str | float:
        """ent_coef as SB3 takes it: the string when learned, else the number."""
        return self.ent_coef if self.ent_coef.startswith("auto") else float(self.ent_coef)


def branch_cap(cfg: ViTaRConfig, chunk_size: int) -> int:
    """The longest branch ViTaR runs, in steps: intervention + continuation, capped."""
    b = cfg.branches
    return min(b.max_chunks, b.intervention_chunks + b.continuation_chunks) * chunk_size


def budget_rule(cfg: ViTaRConfig, options: int, chunk_size: int,
                base_episode_steps: float) -> int:
    """ViTaR's branch collection for one task in simulator steps, by rule:

        (groups + held_out_groups) x (1 + K) branches x min(branch cap, L)

    L, the expected branch length, is the base's mean episode length on the dictionary's
    training seeds (a branch ends with its episode: at success, an early stop or the
    horizon; it starts at the decision step, so L over-counts a little, in RL's favour).
    The base rollouts that locate ViTaR's decision points are not counted."""
    b = cfg.branches
    length = min(branch_cap(cfg, chunk_size), float(base_episode_steps))
    return int(math.ceil((b.groups + b.held_out_groups) * (1 + options) * length))
