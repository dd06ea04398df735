"""Training EGM, then RAM, on one task's branch groups; deterministic for a given seed.

Reads top to bottom: tensors from the groups -> EGM (weighted Bradley-Terry + adaptability
BCE, or a variant) -> EGM frozen, its evidence on the training groups -> RAM targets ->
selector (cross-entropy + residual-mass regulariser) and scale (weighted BCE on logits).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch
from torch.nn import functional as F

from harness.runtime.episode.branches import BranchGroup
from methods.vitar.features import candidate_vectors, decision_vector
from methods.vitar.models import EGM, Scale, Selector
from methods.vitar.settings import ViTaRConfig
from methods.vitar.targets import BASE, GroupTargets, alpha_target, group_targets, ordinal_ranks


def seed_everything(seed: int) -> None:
    torch.manual_seed(seed)
    np.random.seed(seed)
    torch.use_deterministic_algorithms(True)
    torch.set_num_threads(1)  # one thread: bit-identical results and no oversubscription


@dataclass
class TaskData:
    """One task's groups as arrays (decision-time inputs) plus their targets."""

    x: torch.Tensor  # (G, S)
    z: torch.Tensor  # (G, 45)
    candidates: torch.Tensor  # (C, 8)
    targets: list[GroupTargets]


def restore_tolerance(cfg: ViTaRConfig) -> float:
    b = cfg.branches
    return b.relaxed_restore_tolerance if cfg.restoration == "relaxed" else b.restore_tolerance


def task_data(groups: list[BranchGroup], residuals: np.ndarray, bounds: np.ndarray,
              cfg: ViTaRConfig) -> TaskData:
    xs, zs, tg = [], [], []
    restoration = "downweight" if cfg.restoration == "relaxed" else cfg.restoration
    for g in groups:
        xs.append(decision_vector(g.decision, g.task, bounds, cfg.use_m, cfg.use_scene))
        zs.append(np.array(g.decision.z, dtype=np.float32))
        tg.append(group_targets(g, cfg.score, restore_tolerance(cfg), restoration,
                                gap_weight=cfg.egm_loss in ("gap", "restore"),
                                restore_weight=cfg.egm_loss == "restore"))
    return TaskData(torch.tensor(np.array(xs)), torch.tensor(np.array(zs)),
                    torch.tensor(candidate_vectors(residuals, bounds)), tg)


# Gradient steps taken in this process (every batch is one optimiser step): the cost of
# training, read by the method around fit_policy (ViTaR trains in the run's process).
GRADIENT_STEPS = [0]


def _batches(n: int, size: int, gen: torch.Generator):
    order = torch.randperm(n, generator=gen)
    for i in range(0, n, size):
        GRADIENT_STEPS[0] += 1
        yield order[i:i + size]


def _optimiser(params, cfg: ViTaRConfig) -> torch.optim.Optimizer:
    t = cfg.train
    return torch.optim.AdamW(params, lr=t.lr, weight_decay=t.weight_decay)


def egm_loss(model: EGM, data: TaskData, idx: torch.Tensor, cfg: ViTaRConfig) -> torch.Tensor:
    effects, gate = model(data.x[idx], data.candidates)
    adapt = torch.tensor([float(data.targets[i].adaptable) for i in idx.tolist()])
    terms, weights = [], []
    if cfg.egm_loss == "raw_score":  # pointwise regression of the branch score
        q = torch.tensor(np.array([data.targets[i].q for i in idx.tolist()]), dtype=torch.float32)
        rank = F.mse_loss(effects, q)
    else:
        for row, i in enumerate(idx.tolist()):
            for hi, lo, w in data.targets[i].pairs:
                terms.append(effects[row, hi] - effects[row, lo])
                weights.append(w)
        if terms:
            diff, w = torch.stack(terms), torch.tensor(weights, dtype=torch.float32)
            rank = (w * -F.logsigmoid(diff)).sum() / len(terms)
        else:
            rank = effects.sum() * 0.0
    return rank + cfg.train.lambda_adapt * F.binary_cross_entropy_with_logits(gate, adapt)


def train_egm(data: TaskData, cfg: ViTaRConfig) -> tuple[EGM, list[float]]:
    seed_everything(cfg.train.seed)
    model = EGM(data.x.shape[1], data.candidates.shape[1], cfg.train.width)
    model.norm.fit(data.x)
    opt = _optimiser(model.parameters(), cfg)
    gen = torch.Generator().manual_seed(cfg.train.seed)
    curve = []
    for _ in range(cfg.train.epochs):
        total = 0.0
        for idx in _batches(len(data.targets), cfg.train.batch_size, gen):
            loss = egm_loss(model, data, idx, cfg)
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += loss.item() * len(idx)
        curve.append(total / len(data.targets))
    model.eval()
    for p in model.parameters():
        p.requires_grad_(False)
    return model, curve


@dataclass
class Evidence:
    """Frozen EGM's outputs on a set of groups."""

    effects: np.ndarray  # (G, C)
    gate: np.ndarray  # (G,) sigma(g)
    ranks: np.ndarray  # (G, C) within-group ordinal ranks of the effects


def evidence(model: EGM, x: torch.Tensor, candidates: torch.Tensor) -> Evidence:
    with torch.no_grad():
        e, g = model(x, candidates)
    e = e.numpy().astype(float)
    return Evidence(e, torch.sigmoid(g).numpy().astype(float),
                    np.array([ordinal_ranks(row) for row in e]))


def selector_input(x: torch.Tensor, candidates: torch.Tensor, ev: Evidence, variant: str
                   ) -> torch.Tensor:
    """[x, option set, g, ranks]; outcome_only drops the EGM evidence, effect_only drops x."""
    n = len(x)
    options = candidates[1:, 1:].reshape(1, -1).expand(n, -1)
    gate = torch.tensor(ev.gate, dtype=torch.float32)[:, None]
    ranks = torch.tensor(ev.ranks, dtype=torch.float32)
    if variant == "outcome_only":
        return torch.cat([x, options], dim=1)
    if variant == "effect_only":
        return torch.cat([options, gate, ranks], dim=1)
    return torch.cat([x, options, gate, ranks], dim=1)


def scale_input(x: torch.Tensor, option: torch.Tensor, z: torch.Tensor, use_z: bool
                ) -> torch.Tensor:
    return torch.cat([x, option, z] if use_z else [x, option], dim=1)


@dataclass
class RAM:
    selector: Selector | None  # None for egm_greedy
    scale: Scale
    curves: dict[str, list[float]] = field(default_factory=dict)


def train_ram(data: TaskData, ev: Evidence, cfg: ViTaRConfig) -> RAM:
    t, variant = cfg.train, cfg.ram
    seed_everything(t.seed)
    gen = torch.Generator().manual_seed(t.seed)
    target = torch.tensor([tg.target for tg in data.targets])
    curves: dict[str, list[float]] = {"selector": [], "scale": []}
    selector = None
    if variant != "egm_greedy":
        inp = selector_input(data.x, data.candidates, ev, variant)
        rows = torch.arange(len(target))
        if variant == "two_stage":  # residual choice among adaptable states only
            rows = rows[target != BASE]
        selector = Selector(inp.shape[1], data.candidates.shape[0], t.width)
        selector.norm.fit(inp)
        opt = _optimiser(selector.parameters(), cfg)
        low_gate = torch.tensor(ev.gate < t.tau_g)
        for _ in range(t.epochs):
            total = 0.0
            for b in _batches(len(rows), t.batch_size, gen):
                idx = rows[b]
                logits = selector(inp[idx])
                if variant == "two_stage":
                    logits = logits.clone()
                    logits[:, BASE] = -1e9
                loss = F.cross_entropy(logits, target[idx])
                # residual mass where EGM sees no adaptability (sigma(g) < tau_g)
                mass = 1.0 - F.softmax(logits, dim=1)[:, BASE]
                if variant != "two_stage" and bool(low_gate[idx].any()):
                    loss = loss + t.residual_mass * mass[low_gate[idx]].mean()
                opt.zero_grad()
                loss.backward()
                opt.step()
                total += loss.item() * len(idx)
            curves["selector"].append(total / max(1, len(rows)))
        selector.eval()
    # scale: trained on each group's target choice
    observed = [ordinal_ranks(tg.q) for tg in data.targets]
    alpha = torch.tensor([alpha_target(tg.target, ev.ranks[i], observed[i], t.rho, t.tau_a)
                          for i, tg in enumerate(data.targets)], dtype=torch.float32)
    option = data.candidates[target]
    s_in = scale_input(data.x, option, data.z, cfg.use_z)
    weight = torch.where(target == BASE, torch.tensor(t.c_alpha), torch.tensor(1.0))
    if variant == "unweighted":
        weight = torch.ones_like(weight)
    scale = Scale(s_in.shape[1], t.width)
    scale.norm.fit(s_in)
    opt = _optimiser(scale.parameters(), cfg)
    for _ in range(t.epochs):
        total = 0.0
        for idx in _batches(len(alpha), t.batch_size, gen):
            loss = t.lambda_alpha * (weight[idx] * F.binary_cross_entropy_with_logits(
                scale(s_in[idx]), alpha[idx], reduction="none")).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += loss.item() * len(idx)
        curves["scale"].append(total / len(alpha))
    scale.eval()
    return RAM(selector, scale, curves)

