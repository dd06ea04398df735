"""The stability and multiscale protocols' figures (analysis/stability_figures.py,
analysis/multiscale_figures.py), by hand."""

import numpy as np
import pytest
from scipy import stats

from analysis.multiscale_figures import multiscale, project
from analysis.stability_figures import stability


def group(q, delta=0.05, identical=False):
    q = np.asarray(q, dtype=float)  # (K, C) with the base first
    dq = q[:, 1:] - q[:, :1]
    labels = np.where(dq > delta, 1, np.where(dq < -delta, -1, 0))
    return {"q": q[:, 1:].tolist(), "dq": dq.tolist(), "labels": labels.tolist(),
            "identical": identical}


def test_identical_repeats_are_perfectly_stable():
    g = group([[0.5, 1.0, 0.2, 0.5]] * 3, identical=True)
    out = stability([g, g])
    assert out["groups"] == 2 and out["k"] == 3 and out["sd_dq"] == 0.0
    assert out["spearman"] == out["kendall"] == out["labels"] == 1.0
    assert out["p_gt_b"] == out["b_gt_n"] == 1.0 and out["identical"] == 1.0


def test_figures_by_hand():
    # base 0.5; residuals in repeat 0: 1.0 (+), 0.2 (-), 0.5 (0); repeat 1 swaps the last two
    g = group([[0.5, 1.0, 0.2, 0.5], [0.5, 1.0, 0.5, 0.2]])
    out = stability([g])
    # SD (ddof 1) of dq per residual: 0, |0.3 - 0| / sqrt 2 twice
    assert out["sd_dq"] == pytest.approx((0 + 2 * 0.3 / np.sqrt(2)) / 3)
    assert out["spearman"] == pytest.approx(stats.spearmanr([1.0, 0.2, 0.5],
                                                            [1.0, 0.5, 0.2]).statistic)
    assert out["kendall"] == pytest.approx(1 / 3)
    assert out["labels"] == pytest.approx(1 / 3)  # only the first residual keeps its label
    assert out["p_gt_b"] == 1.0 and out["b_gt_n"] == 0.0


def test_an_undefined_rank_pair_is_left_out_and_counted():
    flat = group([[0.0, 0.3, 0.3, 0.3], [0.0, 0.3, 0.9, 0.1]])
    out = stability([flat])
    assert out["spearman"] is None and out["rank_pairs_undefined"] == 1
    with pytest.raises(ValueError, match="K >= 2"):
        stability([group([[0.0, 1.0]])])


def state(q, success=None, alphas=None, choice=3):
    q = np.asarray(q, dtype=float)  # (repeats, scales)
    return {"choice": choice, "q": q.tolist(),
            "success": (np.asarray(success) if success is not None else q > 0.5).tolist(),
            "unsafe": np.zeros_like(q).tolist(), "alphas": alphas or {"vitar": 0.3}}


SCALES = (0.25, 0.5, 0.75, 1.0)


def test_projection_takes_the_nearest_scale_and_the_lower_on_a_tie():
    a = np.array(SCALES)
    assert [project(v, a) for v in (0.0, 0.3, 0.375, 0.9, 1.7)] == [0, 0, 0, 3, 3]


def test_multiscale_rows_by_hand():
    # observed scores (mean of two repeats): [0.2, 1.0, 0.6, 0.2] -> oracle 0.5
    s = state([[0.2, 1.0, 0.6, 0.4], [0.2, 1.0, 0.6, 0.0]], alphas={"vitar": 0.7})
    rows = multiscale([s, state([[0, 0, 0, 0]], choice=0)], SCALES, ["vitar"])
    fixed, vitar, oracle = rows["fixed_1.0"], rows["vitar"], rows["oracle"]
    assert fixed["states"] == 1  # the state without a residual is not counted
    assert (fixed["exact"], fixed["w1"], fixed["error"]) == (0.0, 0.0, 0.5)
    assert fixed["regret"] == pytest.approx(1.0)  # rescaled [0, 1, 0.5, 0]: 1 - 0
    assert (vitar["exact"], vitar["w1"], vitar["error"]) == (0.0, 1.0, 0.25)
    assert vitar["regret"] == pytest.approx(0.5) and vitar["success"] == 1.0
    assert oracle == {"states": 1.0, "exact": 1.0, "w1": 1.0, "error": 0.0, "regret": 0.0,
                      "success": 1.0, "unsafe": 0.0, "vs_fixed": 1.0, "vs_fixed_low": 1.0,
                      "vs_fixed_high": 1.0}  # Fixed-1.0 failed at 1.0 in both repeats


def test_the_paired_gain_over_fixed_has_a_normal_interval():
    # three states: the model's scale succeeds where 1.0 fails in one of them
    states = [state([[0.0, 1.0, 1.0, 0.0]], alphas={"vitar": 0.5}),
              state([[1.0, 1.0, 1.0, 1.0]], alphas={"vitar": 0.5}),
              state([[0.0, 0.0, 0.0, 0.0]], alphas={"vitar": 0.5})]
    row = multiscale(states, SCALES, ["vitar"])["vitar"]
    half = 1.96 * np.std([1.0, 0.0, 0.0], ddof=1) / np.sqrt(3)
    assert row["vs_fixed"] == pytest.approx(1 / 3)
    assert (row["vs_fixed_low"], row["vs_fixed_high"]) == pytest.approx((1 / 3 - half,
                                                                          1 / 3 + half))


def test_tied_scales_all_count_as_the_oracle():
    s = state([[1.0, 1.0, 1.0, 0.0]], alphas={"vitar": 0.26})
    rows = multiscale([s], SCALES, ["vitar"])
    assert rows["vitar"]["exact"] == 1.0 and rows["vitar"]["regret"] == 0.0
    assert rows["fixed_1.0"]["error"] == 0.25  # to the nearest optimal scale, 0.75
    with pytest.raises(ValueError, match="no state selected a residual"):
        multiscale([state([[0, 0, 0, 0]], choice=0)], SCALES, ["vitar"])
