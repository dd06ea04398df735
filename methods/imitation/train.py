"""Training an imitation policy on one task's demonstrations; deterministic for a seed
(one thread, deterministic kernels, a seeded generator for batches, dropout and the
latent's noise)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from harness.kernel.types import ACTION_DIM
from methods.imitation.features import action_chunks, tokens
from methods.imitation.model import ChunkPolicy
from methods.imitation.settings import ACTConfig, ImitationConfig

CURVE_EVERY = 50  # steps per point of the logged loss curve


@dataclass
class Dataset:
    inputs: dict[str, torch.Tensor]  # (N, w) per token; "images" (N, 2, 3, S, S) uint8
    actions: torch.Tensor  # (N, chunk, 7)
    mask: torch.Tensor  # (N, chunk): 1 where the action is real, not padding


def dataset(demos: list[dict[str, Any]], cfg: ImitationConfig) -> Dataset:
    chunk = cfg.model["chunk"]
    parts = [tokens(d["obs"], cfg) for d in demos]
    chunks = [action_chunks(d["actions"], chunk) for d in demos]
    inputs = {k: torch.as_tensor(np.concatenate([p[k] for p in parts]),
                                 dtype=torch.uint8 if k == "images" else torch.float32)
              for k in parts[0]}
    return Dataset(inputs, torch.as_tensor(np.concatenate([c[0] for c in chunks]),
                                           dtype=torch.float32),
                   torch.as_tensor(np.concatenate([c[1] for c in chunks])))


def build_model(cfg: ImitationConfig, widths: dict[str, int]) -> ChunkPolicy:
    m = cfg.model
    act = isinstance(cfg, ACTConfig)
    return ChunkPolicy(widths, ACTION_DIM, m["chunk"], m["d_model"], m["heads"], m["ff"],
                       m["encoder_layers"], m["decoder_layers"], cfg.dropout,
                       cameras=2 if cfg.images else 0,
                       latent_dim=cfg.latent_dim if act else 0, split_grip_head=not act)


def widths_of(data: Dataset) -> dict[str, int]:
    return {k: int(v.shape[1]) for k, v in data.inputs.items() if k != "images"}


def batch_inputs(data: Dataset, idx: torch.Tensor) -> dict[str, torch.Tensor]:
    out = {k: v[idx] for k, v in data.inputs.items()}
    if "images" in out:
        out["images"] = out["images"].float() / 255.0
    return out


def loss_terms(model: ChunkPolicy, data: Dataset, idx: torch.Tensor, cfg: ImitationConfig,
               gen: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """(masked L1 on normalised actions, KL of the latent to N(0, I); 0 without a latent)."""
    inputs = batch_inputs(data, idx)
    target = model.action_norm(data.actions[idx])
    mask = data.mask[idx][..., None]
    kl = target.new_zeros(())
    latent = None
    if model.latent_dim:
        mu, logvar = model.posterior(inputs["proprio"], target)
        eps = torch.randn(mu.shape, generator=gen)
        latent = mu + eps * torch.exp(0.5 * logvar)
        kl = (-0.5 * (1 + logvar - mu.pow(2) - logvar.exp())).sum(-1).mean()
    pred = model(inputs, latent)
    l1 = ((pred - target).abs() * mask).sum() / (mask.sum() * ACTION_DIM)
    return l1, kl


def train(demos: list[dict[str, Any]], cfg: ImitationConfig
          ) -> tuple[ChunkPolicy, dict[str, list[float]]]:
    """The trained policy and its loss curves (mean per CURVE_EVERY steps)."""
    torch.manual_seed(cfg.seed)
    torch.use_deterministic_algorithms(True)
    torch.set_num_threads(1)  # bit-identical results; tasks train in parallel workers
    data = dataset(demos, cfg)
    model = build_model(cfg, widths_of(data))
    for name, norm in model.norms.items():
        norm.fit(data.inputs[name])
    model.action_norm.fit(data.actions)
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    gen = torch.Generator().manual_seed(cfg.seed)
    kl_weight = getattr(cfg, "kl_weight", 0.0)
    curves: dict[str, list[float]] = {"loss": [], "l1": [], "kl": []}
    window: list[tuple[float, float, float]] = []
    n = len(data.actions)
    model.train()
    for _ in range(cfg.steps):
        idx = torch.randint(0, n, (min(cfg.batch_size, n),), generator=gen)
        l1, kl = loss_terms(model, data, idx, cfg, gen)
        loss = l1 + kl_weight * kl
        opt.zero_grad()
        loss.backward()
        opt.step()
        window.append((loss.item(), l1.item(), kl.item()))
        if len(window) == CURVE_EVERY or len(curves["loss"]) * CURVE_EVERY + len(window) \
                == cfg.steps:  # a full window, or the last (partial) one
            for key, values in zip(("loss", "l1", "kl"), zip(*window)):
                curves[key].append(float(np.mean(values)))
            window.clear()
    model.eval()
    return model, curves
