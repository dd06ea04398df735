"""Settings of the imitation baselines. Model sizes are presets (a CPU-s per step apart), not
one size; every field can still be set on its own."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any

# d_model, heads, feed-forward width, encoder layers (the CVAE's and the observation
# encoder's), decoder layers, chunk length. The reference ACT builds 7 decoder layers but
# uses only the first: 1 here.
PRESETS: dict[str, dict[str, int]] = {
    "tiny": {"d_model": 128, "heads": 4, "ff": 512, "encoder_layers": 2, "decoder_layers": 1,
             "chunk": 20},
    "small": {"d_model": 256, "heads": 8, "ff": 1024, "encoder_layers": 4, "decoder_layers": 1,
              "chunk": 40},
}


@dataclass(frozen=True)
class ImitationConfig:
    preset: str = "tiny"
    demos: int = 50  # expert demonstrations per task, on training seeds
    tactile: bool = False  # tactile tokens (m, z) beside the visual and proprioceptive ones
    images: bool = False  # a small CNN over both cameras (the object estimate is always in)
    image_size: int = 64
    steps: int = 3000  # gradient steps per task (0: the initialisation, for comparisons)
    batch_size: int = 64
    lr: float = 1e-3  # on lift_can demos: l1 0.145 after 400 steps, 0.19 with 3e-4
    weight_decay: float = 1e-4
    dropout: float = 0.1
    seed: int = 0

    def __post_init__(self) -> None:
        if self.preset not in PRESETS:
            raise ValueError(f"{type(self).__name__}: preset {self.preset!r} is not one of: "
                             f"{', '.join(PRESETS)}")
        if int(self.steps) < 0:
            raise ValueError(f"{type(self).__name__}: steps must be >= 0 (0: the "
                             f"initialisation), got {self.steps}")
        for name in ("demos", "batch_size", "image_size"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{type(self).__name__}: {name} must be >= 1, got "
                                 f"{getattr(self, name)}")
        if self.lr <= 0:
            raise ValueError(f"{type(self).__name__}: lr must be > 0, got {self.lr}")
        if not 0 <= self.dropout < 1:
            raise ValueError(f"{type(self).__name__}: dropout must be in [0, 1), got "
                             f"{self.dropout}")

    @property
    def model(self) -> dict[str, int]:
        return PRESETS[self.preset]

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "ImitationConfig":
        valid = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - valid)
        if unknown:
            raise ValueError(f"unknown {cls.__name__} setting(s) {unknown}; valid: "
                             f"{sorted(valid)}")
        return cls(**d)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class ACTConfig(ImitationConfig):
    """ACT: a CVAE over the action chunk, L1 + kl_weight x KL, temporal ensembling."""

    latent_dim: int = 32
    kl_weight: float = 10.0
    ensemble_m: float = 0.01  # temporal ensembling: weight exp(-m i), i = 0 the oldest


@dataclass(frozen=True)
class TactileVLAConfig(ImitationConfig):
    """Tactile-VLA-style fusion: the tactile history is a token that attends with the
    visual and proprioceptive ones; separate heads for the motion and the grip."""

    tactile: bool = True
    tactile_history: int = 8  # steps of m (and z) in the tactile token
    ensemble_m: float = 0.01

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.tactile:
            raise ValueError("tactile_vla is a tactile policy: tactile must be true "
                             "(method=act is the same without touch)")
        if self.tactile_history < 1:
            raise ValueError(f"TactileVLAConfig: tactile_history must be >= 1, got "
                             f"{self.tactile_history}")
