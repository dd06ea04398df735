"""`harness compare`: identical reruns, a degraded base caught, too few episodes called
UNDERPOWERED, and the statistics under it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from analysis.paired_comparison import compare_records, newcombe_paired_interval
from harness.kernel.types import EpisodeRecord
from tests.harness_cli import harness


def record(task: str, seed: int, success: bool, seconds: float = 1.0) -> EpisodeRecord:
    return EpisodeRecord(task=task, index=seed, seed=seed, success=success, unsafe=False,
                         stop_reason="success" if success else "horizon", steps=10,
                         progress=1.0 if success else 0.3, seconds=seconds)


def runs(outcomes: dict[str, list[bool]], seconds: float = 1.0) -> dict[str, list[EpisodeRecord]]:
    return {t: [record(t, i, s, seconds) for i, s in enumerate(out)]
            for t, out in outcomes.items()}


def test_newcombe_interval_matches_the_worked_example_and_covers_at_its_level():
    # the paired table (14, 5, 0, 22) of Altman et al., Statistics with Confidence (2000),
    # Table 6.2 (the worked example R's biostatUZH::confIntPairedProportion cites)
    lo, hi = newcombe_paired_interval(both=14, a_only=0, b_only=5, neither=22)
    assert (lo, hi) == pytest.approx((0.0115, 0.2265), abs=5e-4)
    # coverage of the true paired difference over repeated samples, near its 95%
    rng = np.random.default_rng(0)
    probs = np.array([0.35, 0.10, 0.20, 0.35])  # both, A only, B only, neither
    truth = probs[2] - probs[1]
    covered = 0
    for _ in range(2000):
        counts = rng.multinomial(60, probs)
        lo, hi = newcombe_paired_interval(*map(int, counts))
        covered += lo <= truth <= hi
    assert 0.93 <= covered / 2000 <= 0.975


def test_identical_records_are_called_identical_whatever_their_wall_time():
    a = runs({"lift_can": [True, False, True], "insert_tube": [False, False, True]})
    b = runs({"lift_can": [True, False, True], "insert_tube": [False, False, True]}, 9.0)
    c = compare_records(a, b)
    assert c.identical and c.overall.verdict == "HELD" and not c.regressed
    b["lift_can"][1].steps = 11  # same success, a different episode
    c = compare_records(a, b)
    assert not c.identical and not c.tasks["lift_can"].identical
    assert c.tasks["insert_tube"].identical


def test_ten_against_ten_episodes_is_underpowered_not_held():
    a = runs({"lift_can": [True] * 5 + [False] * 5})
    b = runs({"lift_can": [True] * 4 + [False] * 6})
    c = compare_records(a, b)
    assert c.tasks["lift_can"].verdict == "UNDERPOWERED" and c.overall.verdict == "UNDERPOWERED"
    # a small drop on 400 pairs (20 pairs lost, 16 won) rules out one beyond the margin
    a_out = [True] * 200 + [False] * 200
    b_out = [False] * 20 + [True] * 180 + [True] * 16 + [False] * 184
    c = compare_records(runs({"lift_can": a_out}), runs({"lift_can": b_out}))
    assert c.tasks["lift_can"].verdict == "HELD" and c.tasks["lift_can"].ci_low > -0.10


def test_a_clear_drop_regresses_after_holm_and_a_clear_gain_improves():
    a = runs({"t1": [True] * 12, "t2": [False] * 12, "t3": [True] * 6 + [False] * 6})
    b = runs({"t1": [False] * 12, "t2": [True] * 12, "t3": [True] * 6 + [False] * 6})
    c = compare_records(a, b)
    assert c.tasks["t1"].verdict == "REGRESSED" and c.tasks["t2"].verdict == "IMPROVED"
    assert c.tasks["t3"].identical
    # Holm over both signals of the three tasks: the smallest of six p-values is multiplied
    # by 6
    p = sorted([r.p_value for r in c.tasks.values()]
               + [r.progress_p_value for r in c.tasks.values()])
    adjusted = sorted([r.p_adjusted for r in c.tasks.values()]
                      + [r.progress_p_adjusted for r in c.tasks.values()])
    assert adjusted[0] == pytest.approx(6 * p[0])
    assert c.overall.verdict == "REGRESSED" and c.regressed  # any task's regression is one
    assert c.tasks["t1"].changed_seeds == list(range(12)) and c.tasks["t3"].changed == 0
    # pooled, each changed episode is named by its task (the tasks share their seeds)
    assert c.overall.changed == sum(r.changed for r in c.tasks.values())
    assert c.overall.changed_seeds[:2] == ["t1:0", "t1:1"]
    assert len(set(c.overall.changed_seeds)) == c.overall.changed


def test_progress_finds_a_drop_that_success_does_not():
    # the same successes, but B's failures got less far (0.3 -> 0.1) on 20 of 40 starts
    a = runs({"lift_can": [True, False] * 20})
    b = runs({"lift_can": [True, False] * 20})
    for r in b["lift_can"]:
        if not r.success:
            r.progress = 0.1
    c = compare_records(a, b)
    task = c.tasks["lift_can"]
    assert task.a_only == task.b_only == 0 and task.p_value == 1.0
    assert task.progress_difference == pytest.approx(-0.1) and task.progress_p_adjusted < 0.05
    assert task.verdict == "REGRESSED" and c.regressed and task.changed == 20
    # a progress that moved both ways alike is no signal
    for i, r in enumerate(b["lift_can"]):
        if not r.success:
            r.progress = 0.1 if i % 4 == 1 else 0.5
    assert compare_records(a, b).tasks["lift_can"].verdict != "REGRESSED"


def test_runs_without_shared_seeds_or_tasks_are_an_error_naming_them():
    with pytest.raises(ValueError, match="share no task"):
        compare_records(runs({"a": [True]}), runs({"b": [True]}))
    b = {"a": [record("a", 99, True)]}
    with pytest.raises(ValueError, match="no episode seed"):
        compare_records(runs({"a": [True]}), b)


DEGRADABLE = ["tasks=[pull_out_key]", "episodes=12", "progress_bar=false", "videos=0"]


@pytest.mark.slow
def test_compare_says_identical_for_a_rerun_and_regressed_for_a_degraded_base(tmp_path):
    out = tmp_path / "out"
    for name, extra in (("a", []), ("a_again", []),
                        ("worse", ["base.perception_noise=4", "variant=degraded"])):
        res = harness("run", *DEGRADABLE, *extra, f"output_dir={out}", f"run_name={name}",
                      cwd=tmp_path)
        assert res.returncode == 0, res.stderr

    res = harness("compare", "a", "a_again", f"output_dir={out}", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith("identical: all 12 matched episodes are the same")

    # by folder against the newest run of a tag filter (from MLflow's artifacts)
    res = harness("compare", str(out / "a"), "latest:variant=degraded", f"output_dir={out}",
                  f"output={tmp_path / 'report'}", cwd=tmp_path)
    assert res.returncode == 1, res.stderr
    assert "verdict: REGRESSED" in res.stdout
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["verdict"] == "REGRESSED" and report["tasks"]["pull_out_key"]["b_only"] == 0
    assert (tmp_path / "report.md").read_text().startswith("# Comparison")

    res = harness("compare", "a", "nope", f"output_dir={out}", cwd=tmp_path)
    assert res.returncode == 2 and "no run 'nope'" in res.stderr and "a_again" in res.stderr
    res = harness("compare", "a", "latest:colour=red", f"output_dir={out}", cwd=tmp_path)
    assert res.returncode == 2 and "colour" in res.stderr and "method" in res.stderr
