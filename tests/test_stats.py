import pytest

from analysis.stats import summarise, wilson_interval
from harness.kernel.types import EpisodeRecord


@pytest.mark.parametrize("k,n,lo,hi", [
    (0, 10, 0.0, 0.2775),      # standard table values of the Wilson score interval
    (5, 10, 0.2366, 0.7634),
    (10, 10, 0.7225, 1.0),
    (30, 100, 0.2189, 0.3958),
])
def test_wilson_interval_matches_reference_values(k, n, lo, hi):
    got = wilson_interval(k, n)
    assert got == pytest.approx((lo, hi), abs=1e-4)


def test_wilson_rejects_impossible_counts():
    with pytest.raises(ValueError):
        wilson_interval(11, 10)


def _rec(i, success, unsafe=False, error=None, reason=None):
    return EpisodeRecord("t", i, 1_000_000 + i, success, unsafe,
                         reason or ("success" if success else "horizon"), 10, 0.5, 0.1,
                         error=error)


def test_summarise_counts_errors_as_failures():
    recs = [_rec(0, True), _rec(1, False, unsafe=True, reason="slip"),
            _rec(2, False, error="boom", reason="error"), _rec(3, True)]
    s = summarise(recs)
    assert (s["episodes"], s["successes"], s["unsafe"], s["num_errors"]) == (4, 2, 1, 1)
    assert s["success_rate"] == 0.5
    assert s["stop_reasons"] == {"error": 1, "slip": 1, "success": 2}


def _ep(task, seed, success):
    return EpisodeRecord(task, seed, seed, success, False,
                         "success" if success else "horizon", 10, 0.5, 0.1)


def test_paired_difference_by_hand():
    from analysis.stats import paired_difference

    # 6 pairs: a only twice, b only once, three concordant
    d = paired_difference([(1, 0), (1, 0), (0, 1), (1, 1), (0, 0), (1, 1)])
    assert (d["pairs"], d["a_only"], d["b_only"]) == (6, 2, 1)
    se = (3 - 1 / 6) ** 0.5 / 6
    assert d["difference"] == pytest.approx(1 / 6)
    assert d["ci_low"] == pytest.approx(1 / 6 - 1.959964 * se, abs=1e-6)


def test_ablation_orderings_pair_by_task_and_seed_and_name_the_verdicts():
    from analysis.ablation_orderings import full_versus, ordering_report, verdict

    # two tasks share seeds 0..39: full wins every task-0 start and loses none, the
    # random option set fails everything; wo_tac has the same episodes as full
    full = [_ep("a", s, True) for s in range(40)] + [_ep("b", s, s % 2 == 0) for s in range(40)]
    worse = [_ep("a", s, False) for s in range(40)] + [_ep("b", s, s % 2 == 0)
                                                       for s in range(40)]
    d = full_versus(full, worse)
    assert (d["pairs"], d["a_only"], d["b_only"]) == (80, 40, 0)
    assert verdict(d) == "holds" and verdict(full_versus(worse, full)) == "reversed"
    assert verdict(full_versus(full, full)) == "identical episodes"
    report = ordering_report({"full": 0.75, "option_random": 0.25, "wo_tac": 0.75},
                             {"full": full, "option_random": worse, "wo_tac": full})
    assert "| option set | option_random | 31.0% | 25.0% | +50.0 [" in report
    assert "| contact / scale | wo_tac | 46.0% | 75.0% | +0.0 [+0.0, +0.0] | identical" in report
    with pytest.raises(ValueError, match="full method"):
        ordering_report({"wo_tac": 0.5}, {"wo_tac": full})


def test_the_methods_table_has_each_runs_cells_and_the_papers_rows_marked():
    from analysis.paper import MAIN_TABLE, TASK_ORDER
    from analysis.tables import format_methods_table

    task = {"successes": 3, "episodes": 4, "success_ci_low": 0.3, "success_ci_high": 0.95}
    run = {"method": "act", "variant": "tactile=True", "tasks": {"lift_can": task},
           "mean_success_rate": 0.75, "unsafe_rate": 0.25,
           "timing": {"collection_s": 10.0, "training_s": 20.0, "evaluation_s": 5.0}}
    lines = format_methods_table([run], {"ACT": MAIN_TABLE["ACT"]}, TASK_ORDER).splitlines()
    assert lines[2].startswith("| act (tactile=True) | - | - | 3/4 [0.30, 0.95] | -")
    assert lines[2].endswith("| 0.750 | 0.25 | 30 | 5 |")
    assert lines[3].startswith("| ACT (paper, not run here) | 0.42 | 0.28 | 0.20 |")
    assert "| 0.326 |" in lines[3]  # the paper's 32.6%
