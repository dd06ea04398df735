"""The gate's power model (analysis/power.py) against its closed form and against simulated
comparisons run through the real test."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import binom

from analysis.paired_comparison import mcnemar_exact
from analysis.power import detectable_drop, episodes_for, mcnemar_power


def test_without_churn_the_power_is_the_chance_of_enough_lost_episodes():
    # every discordant pair is a loss: significant at 0.0025 once 10 are lost (2 / 2**10)
    assert mcnemar_exact(10, 0) < 0.0025 < mcnemar_exact(9, 0)
    for n in (30, 82, 200):
        assert mcnemar_power(n, 0.15, 0.0, 0.0025) == pytest.approx(binom.sf(9, n, 0.15))


def test_the_power_matches_simulated_comparisons():
    rng = np.random.default_rng(3)
    n, drop, churn, alpha = 120, 0.15, 0.10, 0.005
    hits = 0
    for _ in range(1500):
        # each pair: old-only with churn/2 + drop, new-only with churn/2, else concordant
        u = rng.random(n)
        old_only = int(np.sum(u < churn / 2 + drop))
        new_only = int(np.sum((u >= churn / 2 + drop) & (u < churn + drop)))
        hits += mcnemar_exact(old_only, new_only) < alpha
    assert hits / 1500 == pytest.approx(mcnemar_power(n, drop, churn, alpha), abs=0.035)


def test_episodes_grow_with_churn_and_shrink_with_the_drop():
    base = episodes_for(0.15, 0.10, 0.0025)
    assert mcnemar_power(base, 0.15, 0.10, 0.0025) >= 0.8
    assert mcnemar_power(base - 1, 0.15, 0.10, 0.0025) < 0.8
    assert episodes_for(0.15, 0.0, 0.0025) < base < episodes_for(0.15, 0.2, 0.0025)
    assert episodes_for(0.30, 0.10, 0.0025) < base
    # and the drop those episodes detect is the one they were sized for
    assert detectable_drop(base, 0.10, 0.0025) == 0.15
    assert detectable_drop(5, 0.10, 0.0025) is None  # 5 pairs cannot reach p < 0.0025


def test_bad_settings_name_the_value():
    with pytest.raises(ValueError, match="drop 0"):
        mcnemar_power(10, 0.0, 0.1, 0.05)
    with pytest.raises(ValueError, match="alpha"):
        mcnemar_power(10, 0.1, 0.1, 1.5)
    with pytest.raises(ValueError, match="power"):
        episodes_for(0.1, 0.1, 0.05, power=1.0)
