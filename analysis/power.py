"""The power of the paired success test (analysis.paired_comparison), to size a gate.

Two runs of one method on the same starts differ in an episode's outcome for two reasons:
churn, a change that alters the episodes without moving the rate (in contact-rich physics
any change in the bits does: docs/changes/ik_change measured the reference's discordant
pairs under a 1e-3 rad change of its start posture, 0-14% per task, 28% on one), and a real
drop. The model: of n matched pairs, a fraction `churn` is discordant in either direction
alike (churn/2 each way), and a drop d adds d more pairs that only the old run succeeded
on. The exact McNemar test sees the discordant pairs k ~ Binomial(n, churn + d), of which
the old run's ~ Binomial(k, (churn/2 + d)/(churn + d)); its power is computed exactly.

Churn is the assumption that decides the episodes: with none, 75 pairs find a 15-point
drop at alpha 0.005; with 10%, 149 do. It is a setting, not something one run can measure.
"""

from __future__ import annotations

import functools

import numpy as np
from scipy.stats import binom


def _critical_counts(alpha: float, k_max: int) -> np.ndarray:
    """For each number of discordant pairs k (0..k_max), the fewest old-only pairs j that
    the two-sided exact McNemar test calls significant at alpha (k + 1 where none is)."""
    size = 256
    while size < k_max + 1:
        size *= 2
    return _critical_table(alpha, size)[:k_max + 1]


@functools.lru_cache(maxsize=64)
def _critical_table(alpha: float, size: int) -> np.ndarray:
    crit = np.empty(size, dtype=np.int64)
    for k in range(size):
        j = np.arange(k + 1)
        p = np.minimum(1.0, 2.0 * binom.sf(j - 1, k, 0.5))
        ok = np.flatnonzero((p < alpha) & (2 * j > k))
        crit[k] = ok[0] if ok.size else k + 1
    return crit


def mcnemar_power(pairs: int, drop: float, churn: float, alpha: float) -> float:
    """The probability that `pairs` matched episodes show a drop of `drop` (success-rate
    points, 0-1) as significant at `alpha`, under the churn model above."""
    if pairs < 1:
        raise ValueError(f"pairs must be at least 1, got {pairs}")
    if not 0 < drop <= 1 or not 0 <= churn <= 1 or drop + churn > 1:
        raise ValueError(f"need 0 < drop <= 1, 0 <= churn and drop + churn <= 1; "
                         f"got drop {drop}, churn {churn}")
    if not 0 < alpha < 1:
        raise ValueError(f"alpha must be in (0, 1), got {alpha}")
    discordant = churn + drop
    old_only = (churn / 2 + drop) / discordant
    k = np.arange(pairs + 1)
    crit = _critical_counts(float(alpha), pairs)
    p_k = binom.pmf(k, pairs, discordant)
    p_reject_given_k = binom.sf(crit - 1, k, old_only)
    return float(np.sum(p_k * p_reject_given_k))


def episodes_for(drop: float, churn: float, alpha: float, power: float = 0.8,
                 limit: int = 5000) -> int:
    """The fewest matched pairs whose test finds `drop` with at least `power`. (The exact
    test's power saws up and down with n; this is the first n that reaches it.)"""
    if not 0 < power < 1:
        raise ValueError(f"power must be in (0, 1), got {power}")
    for n in range(1, limit + 1):
        if mcnemar_power(n, drop, churn, alpha) >= power:
            return n
    raise ValueError(f"a drop of {drop:.2f} at churn {churn:.2f} needs more than {limit} "
                     f"episodes for power {power} at alpha {alpha:g}")


def detectable_drop(pairs: int, churn: float, alpha: float, power: float = 0.8) -> float | None:
    """The smallest drop (to the point) that `pairs` matched episodes find with `power`;
    None when not even a drop to zero from a certain success would be found."""
    for points in range(1, 101):
        drop = points / 100
        if drop + churn > 1:
            return None
        if mcnemar_power(pairs, drop, churn, alpha) >= power:
            return drop
    return None
