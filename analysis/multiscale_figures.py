"""The multiscale protocol's figures (the paper's tab:multiscale_scaling), from each
state's scores at every evaluated scale.

Per state: q, success and unsafe at each scale of A (one column per scale), one row per
repeat, and each scale method's continuous prediction. The observed score of a scale is
its mean over repeats; the oracle set is the scales with the highest observed score (ties
are common: a state where every scale succeeds has them all). A prediction is projected to
the nearest scale of A (the lower one on a tie). Then:
- Exact: the projection is in the oracle set; W1: it is within one bin of it;
- Error: the distance, in scale units, from the projection to the nearest oracle scale;
- Regret: 1 minus the projection's score after the state's scores are rescaled to [0, 1]
  (0 where every scale scored the same);
- Success / Unsafe: the mean over repeats of the branch at the projected scale.
- vs_fixed: success minus Fixed-1.0's on the same states, with a normal 95% interval
  (vs_fixed_low, vs_fixed_high): is a scale model's gain more than noise?
Rows: Fixed-1.0 (always 1.0), each scale model given, and the discrete oracle (the lowest
scale of its set), which is an upper reference, not a deployable method.
"""

from __future__ import annotations

from typing import Any

import numpy as np

FIXED, ORACLE = "fixed_1.0", "oracle"


def project(alpha: float, scales: np.ndarray) -> int:
    """Index of the nearest scale (the lower one on a tie)."""
    return int(np.argmin(np.abs(scales - alpha)))


def _state_figures(state: dict[str, Any], scales: np.ndarray, pick: int) -> dict[str, float]:
    q = np.mean(np.asarray(state["q"], dtype=float), axis=0)
    best = np.flatnonzero(q >= q.max() - 1e-12)
    spread = q.max() - q.min()
    scaled = (q - q.min()) / spread if spread > 0 else np.ones_like(q)
    return {"exact": float(pick in best),
            "w1": float(np.min(np.abs(best - pick)) <= 1),
            "error": float(np.min(np.abs(scales[best] - scales[pick]))),
            "regret": float(1.0 - scaled[pick]),
            "success": float(np.mean(np.asarray(state["success"])[:, pick])),
            "unsafe": float(np.mean(np.asarray(state["unsafe"])[:, pick]))}


def oracle_pick(state: dict[str, Any]) -> int:
    q = np.mean(np.asarray(state["q"], dtype=float), axis=0)
    return int(np.flatnonzero(q >= q.max() - 1e-12)[0])


def multiscale(states: list[dict[str, Any]], scales: tuple[float, ...], models: list[str]
               ) -> dict[str, dict[str, float]]:
    """Rows (Fixed-1.0, each model, the oracle): the mean of each figure over states that
    selected a residual; `states` is that count."""
    a = np.asarray(scales, dtype=float)
    run = [s for s in states if s["choice"] != 0]
    if not run:
        raise ValueError("no state selected a residual: nothing to measure")
    rows: dict[str, dict[str, float]] = {}
    methods = [(FIXED, lambda s: project(1.0, a))]
    methods += [(m, lambda s, m=m: project(s["alphas"][m], a)) for m in models]
    methods += [(ORACLE, oracle_pick)]
    fixed = np.array([_state_figures(s, a, project(1.0, a))["success"] for s in run])
    for name, pick in methods:
        figs = [_state_figures(s, a, pick(s)) for s in run]
        rows[name] = {"states": float(len(run)),
                      **{k: float(np.mean([f[k] for f in figs])) for k in figs[0]},
                      **_paired(np.array([f["success"] for f in figs]) - fixed)}
    return rows


def _paired(diff: np.ndarray) -> dict[str, float]:
    """Success minus Fixed-1.0's on the same states: the mean and its normal 95% interval
    (states are independent; the repeats of one state are averaged first)."""
    half = 1.96 * float(np.std(diff, ddof=1)) / np.sqrt(len(diff)) if len(diff) > 1 else 0.0
    mean = float(np.mean(diff))
    return {"vs_fixed": mean, "vs_fixed_low": mean - half, "vs_fixed_high": mean + half}
