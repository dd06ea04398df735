"""Supervision built from branch groups, within each group only (paper Eqs. 3-7, 10, 12).

Pure functions of the recorded branches: scores q = w . phi, relative outcomes against the
base, positive/neutral/negative sets, weighted preference pairs, the adaptability target,
the selector's target and the gain target. Tested against hand-computed cases.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harness.runtime.episode.branches import Branch, BranchGroup
from methods.vitar.settings import ScoreConfig

BASE = 0


def phi(b: Branch, restore_ok: bool) -> np.ndarray:
    """[success, progress, unsafe, retention, restoration]."""
    return np.array([float(b.success), b.progress, float(b.unsafe), b.retention,
                     float(restore_ok)])


def restoration_ok(b: Branch, tolerance: float) -> bool:
    return b.restore_error <= tolerance and b.contact_match


def scores(group: BranchGroup, cfg: ScoreConfig, tolerance: float) -> np.ndarray:
    """q_i(c) for every choice of the group (index 0 = base)."""
    w = np.array([cfg.success, cfg.progress, cfg.unsafe, cfg.retention, cfg.restoration])
    return np.array([w @ phi(b, restoration_ok(b, tolerance)) for b in group.branches])


@dataclass(frozen=True)
class GroupTargets:
    q: np.ndarray  # (C,) scores, base first
    dq: np.ndarray  # (C,) q - q[base]; dq[0] = 0
    label: np.ndarray  # (C,) +1 positive, 0 neutral, -1 negative; base 0
    kappa: np.ndarray  # (C,) reliability: 1 for base or a passed check, else 0.25
    pairs: list[tuple[int, int, float]]  # (preferred, other, weight)
    adaptable: bool
    target: int  # selector target: base, or the best observed positive residual


def group_targets(group: BranchGroup, cfg: ScoreConfig, tolerance: float,
                  restoration: str = "downweight", gap_weight: bool = True,
                  restore_weight: bool = True) -> GroupTargets:
    """restoration: 'downweight' (kappa 0.25 for a failed check), 'strict_pass' (such
    branches dropped from the pairs), 'none' (every branch weight 1); 'relaxed' is
    'downweight' with a looser tolerance, applied by the caller."""
    q = scores(group, cfg, tolerance)
    dq = q - q[BASE]
    label = np.where(dq > cfg.delta, 1, np.where(dq < -cfg.delta, -1, 0))
    label[BASE] = 0
    ok = np.array([restoration_ok(b, tolerance) for b in group.branches])
    ok[BASE] = True
    kappa = np.where(ok, 1.0, cfg.kappa_failed_restore)
    if restoration == "none" or not restore_weight:
        kappa = np.ones_like(kappa)
    usable = ok if restoration == "strict_pass" else np.ones_like(ok)
    pos = [c for c in range(1, len(q)) if label[c] == 1 and usable[c]]
    neu = [c for c in range(1, len(q)) if label[c] == 0 and usable[c]]
    neg = [c for c in range(1, len(q)) if label[c] == -1 and usable[c]]
    raw = [(p, BASE) for p in pos] + [(BASE, n) for n in neg] + [(p, n) for p in pos for n in neu]
    pairs = []
    for hi, lo in raw:
        gap = max(cfg.delta, q[hi] - q[lo]) if gap_weight else 1.0
        pairs.append((hi, lo, float(gap * kappa[hi] * kappa[lo])))
    target = BASE if not pos else int(max(pos, key=lambda c: dq[c]))
    return GroupTargets(q, dq, label, kappa, pairs, bool(pos), target)


def ordinal_ranks(effects: np.ndarray) -> np.ndarray:
    """r(c) in [0, 1]: the within-group rank of each choice's effect (1 = best), ties by
    index; only the order of the current option set is kept."""
    n = len(effects)
    order = np.argsort(effects, kind="stable")
    ranks = np.empty(n)
    ranks[order] = np.arange(n)
    return ranks / max(1, n - 1)


def alpha_target(target: int, ranks_egm: np.ndarray, ranks_observed: np.ndarray,
                 rho: float, tau_a: float) -> float:
    """The gain target: 0 for the base; for a residual, rho x its EGM rank + (1 - rho) x its
    observed rank (the paper gives rho = 0.5 without the formula: this is the harness's
    reading), never below tau_a, so a selected residual is not trained towards no effect."""
    if target == BASE:
        return 0.0
    return float(max(tau_a, rho * ranks_egm[target] + (1.0 - rho) * ranks_observed[target]))
