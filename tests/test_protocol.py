import pytest

from harness.kernel.registry import UnknownName
from harness.runtime.episode.protocol import (
    COHORT_SIZE,
    EVAL_SEED_BASE,
    eval_seed,
    load_suite,
    train_seed,
)


def test_evaluation_and_training_seeds_are_disjoint():
    evals = {eval_seed(s, i) for s in range(5) for i in range(0, COHORT_SIZE, 97)}
    trains = {train_seed(s, i) for s in range(5) for i in range(0, 90_000, 97)}
    assert not evals & trains
    assert min(evals) >= EVAL_SEED_BASE > max(trains)


def test_cohorts_of_different_run_seeds_do_not_overlap():
    a = {eval_seed(0, i) for i in range(COHORT_SIZE)}
    b = {eval_seed(1, i) for i in range(COHORT_SIZE)}
    assert not a & b


def test_seed_arguments_are_checked():
    with pytest.raises(ValueError):
        eval_seed(0, COHORT_SIZE)
    with pytest.raises(ValueError):
        train_seed(10, 0)


def test_univtac_suite_uses_the_100_episode_protocol():
    suite = load_suite("univtac")
    assert suite.episodes_per_task == 100
    assert {"lift_can", "insert_tube"} <= set(suite.tasks)


def test_unknown_suite_lists_the_valid_ones():
    with pytest.raises(UnknownName, match="valid: .*univtac"):
        load_suite("univtak")
