"""The benchmark's aggregates (analysis.aggregates): the IQM, the two-level stratified
bootstrap (against scipy.stats.bootstrap where they coincide) and the probability of
improvement."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from analysis.aggregates import (
    iqm,
    iqm_estimates,
    probability_of_improvement,
    seed_spread,
    statistic_over_tasks,
)


def successes(rate: float, n: int, rng: np.random.Generator) -> np.ndarray:
    return (rng.random(n) < rate).astype(float)


def test_iqm_is_the_mean_of_the_middle_half():
    assert iqm(np.array([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 100.0])) == pytest.approx(3.5)
    assert iqm(np.array([0.5] * 4)) == pytest.approx(0.5)


def test_one_seed_bootstrap_agrees_with_scipy_over_each_tasks_episodes():
    rng = np.random.default_rng(3)
    rates = [0.2, 0.5, 0.9, 0.4, 0.7, 0.3, 0.6]
    tasks = {f"t{i}": successes(r, 100, rng)[None, :] for i, r in enumerate(rates)}
    ours = iqm_estimates({"m": tasks}, reps=4000, seed=1)["m"]
    theirs = stats.bootstrap([t[0] for t in tasks.values()],
                             statistic_over_tasks(lambda x: iqm(x, axis=-1)),
                             n_resamples=4000, method="percentile", vectorized=True,
                             random_state=np.random.default_rng(2)).confidence_interval
    assert ours.value == pytest.approx(iqm(np.array([t.mean() for t in tasks.values()])))
    assert ours.low == pytest.approx(theirs.low, abs=0.012)
    assert ours.high == pytest.approx(theirs.high, abs=0.012)


def test_the_seed_level_widens_the_interval_when_seeds_disagree():
    rng = np.random.default_rng(4)
    steady = {f"t{i}": np.stack([successes(0.5, 100, rng) for _ in range(3)])
              for i in range(5)}
    noisy = {f"t{i}": np.stack([successes(r, 100, rng) for r in (0.1, 0.5, 0.9)])
             for i in range(5)}
    est = iqm_estimates({"steady": steady, "noisy": noisy}, reps=3000)
    assert est["noisy"].high - est["noisy"].low > 2 * (est["steady"].high - est["steady"].low)


def test_probability_of_improvement_reads_the_order_of_the_seeds():
    rng = np.random.default_rng(5)
    good = {f"t{i}": np.stack([successes(0.9, 100, rng) for _ in range(3)]) for i in range(4)}
    bad = {f"t{i}": np.stack([successes(0.1, 100, rng) for _ in range(2)]) for i in range(4)}
    poi = probability_of_improvement({"vitar": good, "other": bad, "same": good}, "vitar",
                                     reps=2000)
    assert poi["other"].value == 1.0 and poi["other"].low == 1.0
    assert poi["same"].value == pytest.approx(0.5)  # ties count half
    assert poi["same"].low < 0.5 < poi["same"].high


def test_seed_spread_is_the_mean_and_range_of_the_seeds_rates():
    cells = np.array([[1, 1, 0, 0], [1, 0, 0, 0], [1, 1, 1, 1]], dtype=float)
    assert seed_spread(cells) == pytest.approx((0.5833333, 0.25, 1.0))
