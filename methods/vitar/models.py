"""EGM and RAM networks (Supplementary "Architecture and Optimization"; width 128).

EGM: state encoder (2 x linear + ReLU), candidate encoder (linear + ReLU), effect head
(linear-ReLU-linear) on [state, candidate] -> e(c); gate head (linear-ReLU-linear) on the
encoded state -> adaptability logit g. RAM: a selector MLP (two width-128 ReLU layers) ->
one logit per action class, and a scale MLP of the same pattern -> one gain logit.
Inputs are standardised with statistics of the training data, stored with the weights.
"""

from __future__ import annotations

import torch
from torch import nn

from methods.standardise import Standardise


def mlp(inp: int, width: int, out: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(inp, width), nn.ReLU(), nn.Linear(width, width), nn.ReLU(),
                         nn.Linear(width, out))


class EGM(nn.Module):
    def __init__(self, state_dim: int, candidate_dim: int = 8, width: int = 128) -> None:
        super().__init__()
        self.norm = Standardise(state_dim)
        self.state = nn.Sequential(nn.Linear(state_dim, width), nn.ReLU(),
                                   nn.Linear(width, width), nn.ReLU())
        self.candidate = nn.Sequential(nn.Linear(candidate_dim, width), nn.ReLU())
        self.effect = nn.Sequential(nn.Linear(2 * width, width), nn.ReLU(), nn.Linear(width, 1))
        self.gate = nn.Sequential(nn.Linear(width, width), nn.ReLU(), nn.Linear(width, 1))

    def forward(self, x: torch.Tensor, candidates: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor]:
        """x (B, S), candidates (C, 8) -> effects (B, C), gate logits (B,)."""
        h = self.state(self.norm(x))
        c = self.candidate(candidates)
        pairs = torch.cat([h[:, None, :].expand(-1, len(c), -1),
                           c[None, :, :].expand(len(h), -1, -1)], dim=-1)
        return self.effect(pairs).squeeze(-1), self.gate(h).squeeze(-1)


class Selector(nn.Module):
    def __init__(self, input_dim: int, classes: int, width: int = 128) -> None:
        super().__init__()
        self.norm = Standardise(input_dim)
        self.net = mlp(input_dim, width, classes)

    def forward(self, inp: torch.Tensor) -> torch.Tensor:
        return self.net(self.norm(inp))


class Scale(nn.Module):
    """One gain logit; a single sigmoid at deployment (BCEWithLogits in training)."""

    def __init__(self, input_dim: int, width: int = 128) -> None:
        super().__init__()
        self.norm = Standardise(input_dim)
        self.net = mlp(input_dim, width, 1)

    def forward(self, inp: torch.Tensor) -> torch.Tensor:
        return self.net(self.norm(inp)).squeeze(-1)
