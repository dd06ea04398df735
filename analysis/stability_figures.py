"""The stability protocol's figures (the paper's tab:sensitivity b and
tab:branch_stability_supp), from each group's repeated scores and labels.

Per group: q, dq = q - q(base) and labels (+1 / 0 / -1 by the margin delta) of its
residuals, in each of K repeats. Then, over groups:
- SD(dq): the sample SD (ddof 1) of each residual's dq across the K repeats, averaged over
  every (group, residual);
- Rank: Spearman's rho and Kendall's tau-b of the residuals' q between every two repeats,
  averaged over (group, pair). Two repeats with equal q's agree perfectly (1, ties
  included); where one repeat's q's are all equal and the other's are not, the
  correlation is undefined and left out (`rank_pairs_undefined` counts them);
- Labels: the share of (group, residual, pair of repeats) with the same label;
- P>B / B>N agreement: of the residuals labelled positive (negative) in one repeat, the
  share labelled so in another, over ordered pairs of repeats;
- identical: the share of groups whose K repeats gave the same branches in every field.
"""

from __future__ import annotations

import warnings
from itertools import combinations, permutations
from typing import Any

import numpy as np
from scipy import stats


def _rank_pair(a: np.ndarray, b: np.ndarray) -> tuple[float, float] | None:
    if np.array_equal(a, b):
        return 1.0, 1.0
    if np.ptp(a) == 0 or np.ptp(b) == 0:
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rho = stats.spearmanr(a, b).statistic
        tau = stats.kendalltau(a, b).statistic
    return float(rho), float(tau)


def _share(hits: list[bool]) -> float | None:
    return float(np.mean(hits)) if hits else None


def stability(groups: list[dict[str, Any]]) -> dict[str, Any]:
    """Figures over groups, each {"q", "dq", "labels": (K, R) lists, "identical": bool}."""
    if not groups:
        raise ValueError("no groups to measure")
    k = len(groups[0]["dq"])
    if k < 2 or any(len(g["dq"]) != k for g in groups):
        raise ValueError(f"every group needs the same K >= 2 repeats, got "
                         f"{sorted({len(g['dq']) for g in groups})}")
    sds, rhos, taus, labels, pos, neg, undefined = [], [], [], [], [], [], 0
    for g in groups:
        q, dq, lab = (np.asarray(g[key], dtype=float) for key in ("q", "dq", "labels"))
        sds += np.std(dq, axis=0, ddof=1).tolist()
        for a, b in combinations(range(k), 2):
            pair = _rank_pair(q[a], q[b])
            if pair is None:
                undefined += 1
            else:
                rhos.append(pair[0])
                taus.append(pair[1])
            labels += (lab[a] == lab[b]).tolist()
        for a, b in permutations(range(k), 2):
            pos += (lab[b][lab[a] == 1] == 1).tolist()
            neg += (lab[b][lab[a] == -1] == -1).tolist()
    return {"groups": len(groups), "k": k, "sd_dq": float(np.mean(sds)),
            "spearman": _share(rhos), "kendall": _share(taus), "labels": _share(labels),
            "p_gt_b": _share(pos), "b_gt_n": _share(neg),
            "rank_pairs_undefined": undefined,
            "identical": float(np.mean([bool(g["identical"]) for g in groups]))}
