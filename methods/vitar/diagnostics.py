"""Offline diagnostics on held-out branch groups (never policy inputs).

P>B / B>N: how often frozen EGM orders positive over base, base over negative. FPR at 80%
recall of the adaptability gate. Off.T1: the selector's top-1 equals the best observed
positive residual, over held-out groups that have one. Coverage and best gain describe the
option set itself: does the dictionary contain a fix, and how large is it.

The oracle (`oracle`) judges the dictionary and the decision points before any selector is
trained, from the branch outcomes alone: of the groups whose base branch fails, the share
that some residual turns into a success (what a perfect selector could recover), and of the
groups whose base branch succeeds, the share of residual branches that fail (what a wrong
choice costs). `chosen` is the trained selector's own choice read against the same
branches: its success at those decision points, the base failures it fixes and the base
successes it breaks - an offline preview, on training seeds, of what deployment gains.
"""

from __future__ import annotations

import numpy as np

from harness.runtime.episode.branches import BranchGroup
from methods.vitar.targets import BASE, GroupTargets


def ordering_accuracy(effects: np.ndarray, targets: list[GroupTargets]
                      ) -> tuple[float | None, float | None]:
    pb, bn = [], []
    for e, t in zip(effects, targets):
        for c in range(1, len(t.label)):
            if t.label[c] == 1:
                pb.append(e[c] > e[BASE])
            elif t.label[c] == -1:
                bn.append(e[BASE] > e[c])
    return (float(np.mean(pb)) if pb else None, float(np.mean(bn)) if bn else None)


def fpr_at_recall(scores: np.ndarray, labels: np.ndarray, recall: float = 0.8
                  ) -> float | None:
    """False-positive rate at the highest threshold whose recall reaches `recall`."""
    pos, neg = scores[labels == 1], scores[labels == 0]
    if not len(pos) or not len(neg):
        return None
    k = int(np.ceil(recall * len(pos)))
    threshold = np.sort(pos)[::-1][k - 1]
    return float(np.mean(neg >= threshold))


def top1_agreement(choices: np.ndarray, targets: list[GroupTargets]) -> float | None:
    hits = [c == t.target for c, t in zip(choices, targets) if t.adaptable]
    return float(np.mean(hits)) if hits else None


def option_coverage(targets: list[GroupTargets]) -> tuple[float, float | None]:
    """(fraction of groups with a positive residual, mean best gain dq over those)."""
    gains = [float(t.dq[1:].max()) for t in targets if t.adaptable]
    return (len(gains) / max(1, len(targets)), float(np.mean(gains)) if gains else None)


def summarise(effects: np.ndarray, gate: np.ndarray, choices: np.ndarray,
              targets: list[GroupTargets]) -> dict[str, float | None]:
    pb, bn = ordering_accuracy(effects, targets)
    labels = np.array([int(t.adaptable) for t in targets])
    coverage, gain = option_coverage(targets)
    return {"p_gt_b": pb, "b_gt_n": bn, "fpr_at_80_recall": fpr_at_recall(gate, labels),
            "off_t1": top1_agreement(choices, targets), "positive_coverage": coverage,
            "best_gain": gain, "groups": float(len(targets))}


def oracle(groups: list[BranchGroup]) -> dict[str, float | None]:
    """Success of the base branch and of the best branch per group, the share of base
    failures some residual fixes, and the share of residual branches that fail where the
    base succeeds (None where there is nothing to divide by)."""
    base_ok = np.array([g.branches[BASE].success for g in groups], dtype=bool)
    fixed = np.array([any(b.success for b in g.branches[1:]) for g in groups], dtype=bool)
    broken = [not b.success for g, ok in zip(groups, base_ok) if ok for b in g.branches[1:]]
    fails = int((~base_ok).sum())
    return {"base_success": float(base_ok.mean()) if len(groups) else None,
            "oracle_success": float((base_ok | fixed).mean()) if len(groups) else None,
            "base_failures": float(fails),
            "fixable_share": float((fixed & ~base_ok).sum() / fails) if fails else None,
            "breakage": float(np.mean(broken)) if broken else None}


def oracle_by_event(groups: list[BranchGroup]) -> dict[str, dict[str, float | None]]:
    """The oracle of each kind of decision event on its own: where a task's corrections
    exist, and which of its decision points only cost (training seeds: for choosing a
    task's decision_events)."""
    kinds = sorted({g.decision.event for g in groups})
    return {k: oracle([g for g in groups if g.decision.event == k]) for k in kinds}


def chosen(groups: list[BranchGroup], choices: np.ndarray) -> dict[str, float | None]:
    """The selector's choice per group (0 = base) against the group's branches."""
    base_ok = np.array([g.branches[BASE].success for g in groups], dtype=bool)
    ok = np.array([g.branches[int(c)].success for g, c in zip(groups, choices)], dtype=bool)
    fails, wins = int((~base_ok).sum()), int(base_ok.sum())
    return {"chosen_success": float(ok.mean()) if len(groups) else None,
            "chosen_fixes": float((ok & ~base_ok).sum() / fails) if fails else None,
            "chosen_breaks": float((~ok & base_ok).sum() / wins) if wins else None}
