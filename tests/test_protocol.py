import pytest

from harness.kernel.registry import UnknownName
from harness.runtime.episode.protocol import (
    COHORT_SIZE,
    COHORTS,
    EVAL_SEED_BASE,
    SeedLeak,
    calibration_seed,
    eval_seed,
    load_suite,
    seed_range,
    seed_use,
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


def test_the_three_seed_ranges_are_disjoint_at_their_edges():
    last_eval = eval_seed(COHORTS - 1, COHORT_SIZE - 1)
    first_cal, last_cal = calibration_seed(0, 0), calibration_seed(COHORTS - 1, COHORT_SIZE - 1)
    assert seed_range(train_seed(9, 99_999)) == "training"
    assert seed_range(eval_seed(0, 0)) == seed_range(last_eval) == "evaluation"
    assert seed_range(first_cal) == seed_range(last_cal) == "calibration"
    assert last_eval < first_cal
    with pytest.raises(ValueError, match="no range"):
        seed_range(last_cal + 1)
    with pytest.raises(ValueError, match="run seed"):
        eval_seed(COHORTS, 0)


def test_training_and_calibration_may_not_start_an_evaluation_episode():
    """The guard is at every episode start (rollout.start_episode): a training job, or a
    calibration, that reaches an evaluation seed stops before the reset."""
    from harness.bases.scripted import ScriptedReference
    from harness.runtime.episode.rollout import RolloutConfig, start_episode
    from harness.tasks import TASKS

    class NoSim:  # the guard must fire before anything touches the simulator
        def __getattr__(self, name):
            raise AssertionError(f"the simulator was used ({name}) for a refused seed")

    task, base = TASKS.get("lift_can")(), ScriptedReference()
    for use in ("training", "calibration"):
        with seed_use(use), pytest.raises(SeedLeak, match=f"{use} reached evaluation seed"):
            start_episode(NoSim(), task, base, eval_seed(0, 3), RolloutConfig())
    with pytest.raises(ValueError, match="seed use 'tuning'"):
        with seed_use("tuning"):
            pass


def test_a_training_job_on_a_worker_runs_under_the_training_guard():
    from harness.runtime.execution.jobs import EpisodeJob, Job
    from harness.runtime.execution.worker import Worker, WorkerSpec

    class StartsAnEpisode(Job):
        def run(self, ctx):
            from harness.runtime.episode.rollout import start_episode

            return start_episode(ctx.sim, ctx.task("lift_can"), ctx.base, eval_seed(0, 0),
                                 ctx.rollout)

    worker = Worker(WorkerSpec(sim="pybullet", method="reference"))
    try:
        with pytest.raises(SeedLeak):
            worker(StartsAnEpisode())
        assert worker(EpisodeJob("lift_can", 0, eval_seed(0, 0))).seed == eval_seed(0, 0)
    finally:
        worker.close()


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
