"""ViTaR's settings: the paper's constants (Supplementary, "Reported Training and Inference
Settings") and one switch per ablation. Every ablation is a value here, never a copy of the
code (methods/vitar/README.md, "Ablations are switches")."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from typing import Any

from harness.runtime.episode.branches import DECISION_RULES

OPTION_SETS = ("structured", "random")
EGM_LOSSES = ("raw_score", "pair_rank", "gap", "restore")  # restore = full EGM
RAM_VARIANTS = ("egm_greedy", "outcome_only", "effect_only", "unweighted", "two_stage", "full")
RESTORATIONS = ("strict_pass", "downweight", "none", "relaxed")


def _choice(name: str, value: str, valid: tuple[str, ...]) -> None:
    if value not in valid:
        raise ValueError(f"vitar {name} {value!r} is not one of: {', '.join(valid)}")


@dataclass(frozen=True)
class BranchConfig:
    # Restored decision groups per task. The paper uses 20; here 40, because a group is
    # cheap (about 0.1 s of simulation per branch) and 20 groups of 7 branches left the
    # selector few positive examples per task.
    groups: int = 40
    held_out_groups: int = 20  # extra groups on other training seeds, for diagnostics only
    # Decision points: the base's contact events (harness.runtime.episode.events), up to
    # `decisions_per_episode` per training rollout; ViTaR decides at the same events when
    # deployed. "touching": one step per rollout among those where both pads touch, and a
    # decision at every step when deployed (the rule before contact events).
    decision_rule: str = "contact_events"
    decisions_per_episode: int = 3
    # 7 branches per group = base + 6 residuals: with 4, the signed components of tasks
    # that move both ways along several axes crowded out the gripper (lift_can's fix)
    residuals_per_group: int = 6
    intervention_chunks: int = 1  # intervention_chunk_count
    continuation_chunks: int = 30
    max_chunks: int = 70
    # Restoration check: the restored state's pose-vector error against the snapshot, and
    # the same bodies touching the same pads.
    restore_tolerance: float = 1e-4
    relaxed_restore_tolerance: float = 1e-2  # the "Relaxed threshold" treatment


@dataclass(frozen=True)
class ScoreConfig:
    """q = w . phi (fixed weights, used only within a group)."""

    success: float = 1.0
    progress: float = 0.5
    unsafe: float = -0.5  # early stop or safety violation
    retention: float = 0.2  # fraction of branch steps with markers active on both pads
    restoration: float = 0.1  # 1 if the restoration check passed
    delta: float = 0.05  # positive / neutral / negative split
    kappa_failed_restore: float = 0.25


@dataclass(frozen=True)
class TrainConfig:
    width: int = 128
    lr: float = 1e-3
    weight_decay: float = 1e-4
    batch_size: int = 128
    epochs: int = 120
    seed: int = 0
    lambda_adapt: float = 1.0
    lambda_alpha: float = 1.0
    # RAM target constants (values from the paper; how each enters is this harness's
    # reading, as the paper does not give the formulas: see methods/vitar/README.md).
    rho: float = 0.50
    tau_a: float = 0.15
    tau_g: float = 0.20
    c_alpha: float = 0.50
    residual_mass: float = 0.05  # the selector's "lightweight residual-mass regularizer"


@dataclass(frozen=True)
class ViTaRConfig:
    # A residual's size per step as a fraction of the shared per-action safety bound
    # (0.03 m, 0.2 rad, 0.02 m of gripper): one global value, never tuned per task.
    residual_fraction: float = 0.25
    # Each dictionary direction at these multiples of residual_fraction (the paper's
    # multiscale bins as options): (1.0,) is the paper's dictionary; (1.0, 0.25) adds a
    # fine copy of every direction (corrections of a few mm or degrees).
    residual_scales: tuple[float, ...] = (1.0,)
    option_set: str = "structured"
    use_m: bool = True  # False: "w/o State"
    # The scene estimate in x_i (Observation.objects(): what the frozen base believes), as
    # the paper's x_i has visual observations; False: touch, proprioception and the base's
    # chunk only (this harness's ViTaR before the perception model).
    use_scene: bool = True
    use_z: bool = True  # False: "w/o Tac"
    fixed_scale: float | None = None  # a constant gain: "Fixed Scale"
    egm_loss: str = "restore"
    ram: str = "full"
    restoration: str = "downweight"
    training_episodes: int = 20  # reference rollouts on training seeds for the dictionary
    branches: BranchConfig = field(default_factory=BranchConfig)
    score: ScoreConfig = field(default_factory=ScoreConfig)
    train: TrainConfig = field(default_factory=TrainConfig)

    def __post_init__(self) -> None:
        _choice("option_set", self.option_set, OPTION_SETS)
        _choice("egm_loss", self.egm_loss, EGM_LOSSES)
        _choice("ram", self.ram, RAM_VARIANTS)
        _choice("restoration", self.restoration, RESTORATIONS)
        _choice("branches.decision_rule", self.branches.decision_rule, DECISION_RULES)
        b = self.branches
        for name in ("groups", "decisions_per_episode", "intervention_chunks", "max_chunks",
                     "residuals_per_group"):
            if int(getattr(b, name)) < 1:
                raise ValueError(f"vitar branches.{name} must be >= 1, got {getattr(b, name)}")
        if b.held_out_groups < 0:
            raise ValueError(f"vitar branches.held_out_groups must be >= 0, got "
                             f"{b.held_out_groups}")
        if b.decision_rule == "touching" and b.decisions_per_episode != 1:
            raise ValueError("vitar branches.decision_rule=touching takes one decision per "
                             f"episode, got decisions_per_episode={b.decisions_per_episode}")
        if not 0 < self.residual_fraction <= 1:
            raise ValueError(f"vitar residual_fraction must be in (0, 1], got "
                             f"{self.residual_fraction}")
        object.__setattr__(self, "residual_scales", tuple(float(v) for v in
                                                          self.residual_scales))
        if not self.residual_scales or not all(0 < v <= 1 for v in self.residual_scales) \
                or len(set(self.residual_scales)) != len(self.residual_scales):
            raise ValueError(f"vitar residual_scales must be distinct values in (0, 1], got "
                             f"{list(self.residual_scales)}")
        if self.fixed_scale is not None and not 0 <= self.fixed_scale <= 1:
            raise ValueError(f"vitar fixed_scale must be in [0, 1] or null, got "
                             f"{self.fixed_scale}")

    @staticmethod
    def from_dict(d: dict[str, Any]) -> "ViTaRConfig":
        """Strict: an unknown key fails with the valid ones."""
        subs = {"branches": BranchConfig, "score": ScoreConfig, "train": TrainConfig}
        valid = {f.name for f in fields(ViTaRConfig)}
        unknown = sorted(set(d) - valid)
        if unknown:
            raise ValueError(f"unknown vitar setting(s) {unknown}; valid: {sorted(valid)}")
        kwargs = dict(d)
        for key, cls in subs.items():
            if key in kwargs and isinstance(kwargs[key], dict):
                sub_valid = {f.name for f in fields(cls)}
                bad = sorted(set(kwargs[key]) - sub_valid)
                if bad:
                    raise ValueError(f"unknown vitar {key} setting(s) {bad}; valid: "
                                     f"{sorted(sub_valid)}")
                kwargs[key] = cls(**kwargs[key])
        return ViTaRConfig(**kwargs)

    def to_dict(self) -> dict[str, Any]:
        """Plain YAML/JSON values (a tuple as a list, as a config file gives it back)."""
        d = asdict(self)
        d["residual_scales"] = list(self.residual_scales)
        return d
