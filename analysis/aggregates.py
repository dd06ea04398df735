"""Aggregates over tasks and training seeds, as the statistical-precipice paper (Agarwal et
al., NeurIPS 2021) recommends: the interquartile mean (IQM) over task x seed, stratified
bootstrap 95% intervals and the probability of improvement.

rliable (the paper's library) does not import beside this project's pins: its arch < 8
fails on this pandas (`deprecate_kwarg`). scipy.stats.bootstrap resamples one level only,
and with 1 to 3 training seeds a bootstrap over seeds alone rests on 1 to 3 numbers and
ignores that each cell is 100 episodes. So the bootstrap here is the harness's own,
stratified by task and two-level: per task, the seeds are drawn with replacement, then
each drawn seed's episodes. Episodes are drawn by index, the same indices for every
method: the methods were evaluated on the same starts, and the pairing is kept. With one
seed it reduces to scipy.stats.bootstrap over each task's episodes (tests check the two
agree).

Scores: method -> task -> array (seeds, episodes) of 0/1 successes, rows in seed order,
columns in episode-index order (the same starts for every method).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
from scipy.stats import trim_mean

Scores = Mapping[str, Mapping[str, np.ndarray]]  # method -> task -> (seeds, episodes)
REPS = 10_000


def iqm(values: np.ndarray, axis: int = -1) -> np.ndarray | float:
    """The interquartile mean: the mean of the middle 50% (25% trimmed at either end)."""
    return trim_mean(values, 0.25, axis=axis)


def cell_rates(scores: Mapping[str, np.ndarray]) -> np.ndarray:
    """One method's success rate per (seed, task): (seeds x tasks,) flattened."""
    return np.concatenate([s.mean(axis=1) for s in scores.values()])


@dataclass(frozen=True)
class Estimate:
    value: float
    low: float
    high: float

    def text(self, signed: bool = False) -> str:
        f = "{:+.3f}" if signed else "{:.3f}"
        return f"{f.format(self.value)} [{f.format(self.low)}, {f.format(self.high)}]"


def resampled_rates(scores: Scores, reps: int = REPS, seed: int = 0
                    ) -> dict[str, dict[str, np.ndarray]]:
    """method -> task -> (reps, seeds) resampled success rates; per task the episode
    indices of a seed slot are shared by every method (paired starts). One set serves
    both iqm_estimates and probability_of_improvement."""
    rng = np.random.default_rng(seed)
    tasks = list(next(iter(scores.values())))
    out: dict[str, dict[str, np.ndarray]] = {m: {} for m in scores}
    for task in tasks:
        n = next(iter(scores.values()))[task].shape[1]
        slots = max(s[task].shape[0] for s in scores.values())
        episodes = rng.integers(0, n, size=(slots, reps, n))  # shared across methods
        for method, per_task in scores.items():
            cells = per_task[task]  # (seeds, n)
            seeds = cells.shape[0]
            chosen = rng.integers(0, seeds, size=(reps, seeds))
            rates = np.empty((reps, seeds))
            for j in range(seeds):
                rates[:, j] = cells[chosen[:, j][:, None], episodes[j]].mean(axis=1)
            out[method][task] = rates
    return out


def _interval(point: float, samples: np.ndarray) -> Estimate:
    lo, hi = np.percentile(samples, [2.5, 97.5])
    return Estimate(float(point), float(lo), float(hi))


def iqm_estimates(scores: Scores, reps: int = REPS, seed: int = 0,
                  boot: dict[str, dict[str, np.ndarray]] | None = None) -> dict[str, Estimate]:
    """Per method: the IQM over task x seed, with its stratified bootstrap 95% interval
    (over `boot`, resampled_rates', when given)."""
    boot = boot or resampled_rates(scores, reps, seed)
    out = {}
    for method, per_task in scores.items():
        samples = np.concatenate([boot[method][t] for t in per_task], axis=1)
        out[method] = _interval(float(iqm(cell_rates(per_task))), iqm(samples, axis=1))
    return out


def _improvement(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """P(X > Y) + P(X = Y)/2 between the seeds of x (..., sx) and y (..., sy)."""
    gt = (x[..., :, None] > y[..., None, :]).mean(axis=(-1, -2))
    eq = (x[..., :, None] == y[..., None, :]).mean(axis=(-1, -2))
    return gt + 0.5 * eq


def probability_of_improvement(scores: Scores, of: str, reps: int = REPS, seed: int = 0,
                               boot: dict[str, dict[str, np.ndarray]] | None = None
                               ) -> dict[str, Estimate]:
    """P(`of` beats each other method on a task): per task, over every pair of their seeds'
    success rates (a tie counts half), averaged over the tasks; stratified bootstrap 95%
    intervals on the shared resamples (`boot`, resampled_rates', when given)."""
    boot = boot or resampled_rates(scores, reps, seed)
    x = scores[of]
    out = {}
    for method, y in scores.items():
        if method == of:
            continue
        point = np.mean([_improvement(x[t].mean(axis=1), y[t].mean(axis=1)) for t in x])
        samples = np.mean([_improvement(boot[of][t], boot[method][t]) for t in x], axis=0)
        out[method] = _interval(float(point), samples)
    return out


def seed_spread(cells: np.ndarray) -> tuple[float, float, float]:
    """One task's (mean, min, max) over its seeds' success rates."""
    rates = cells.mean(axis=1)
    return float(rates.mean()), float(rates.min()), float(rates.max())


def statistic_over_tasks(statistic: Callable[[np.ndarray], float]
                         ) -> Callable[..., float]:
    """For scipy.stats.bootstrap with one sample per task: the statistic of the tasks'
    mean successes (the one-seed case of iqm_estimates, for the cross-check)."""
    def over(*tasks: np.ndarray, axis: int = -1) -> np.ndarray:
        return statistic(np.stack([t.mean(axis=axis) for t in tasks], axis=-1))
    return over
