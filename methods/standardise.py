"""Input and output standardisation for the learned methods' networks: a fixed per-feature
mean and std of the training data, kept as buffers so they are saved with the weights."""

from __future__ import annotations

import torch
from torch import nn


class Standardise(nn.Module):
    """`unbiased`: the sample std (n - 1) rather than the population's; the imitation
    baselines were trained with it, ViTaR without, and each keeps its own so that a
    retrained model is bit-identical to a published one."""

    def __init__(self, dim: int, unbiased: bool = False) -> None:
        super().__init__()
        self.unbiased = unbiased
        self.register_buffer("mean", torch.zeros(dim))
        self.register_buffer("std", torch.ones(dim))

    def fit(self, x: torch.Tensor) -> None:
        """Statistics over every leading dimension (steps, chunk positions) per feature."""
        flat = x.reshape(-1, x.shape[-1])
        self.mean.copy_(flat.mean(0))
        self.std.copy_(flat.std(0, unbiased=self.unbiased).clamp_min(1e-6))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.mean) / self.std

    def inverse(self, x: torch.Tensor) -> torch.Tensor:
        return x * self.std + self.mean
