"""Executors return the same results whichever process runs a job; jobs run themselves."""

from dataclasses import dataclass

import pytest

from harness.runtime import executors
from harness.runtime.jobs import EpisodeJob, Job
from harness.runtime.worker import WorkerSpec

SPEC = WorkerSpec(sim="pybullet", method="reference")
EPISODES = [EpisodeJob(t, i, 1_000_000 + i) for t in ("lift_can", "insert_tube")
            for i in range(2)]


@dataclass(frozen=True)
class HandOverHeight(Job):
    """A job of the test's own: the grasp height at a task's hand-over."""

    task: str
    seed: int

    def run(self, ctx):
        ctx.task(self.task).reset(ctx.sim, self.seed)
        return self.seed, float(ctx.sim.state().robot.ee_pose.p[2])


def _key(records):
    return sorted((r.task, r.index, r.success, r.stop_reason, r.steps, round(r.progress, 12))
                  for r in records)


def test_processes_match_serial():
    serial = list(executors.run("serial", SPEC, EPISODES))
    parallel = list(executors.run("processes", SPEC, EPISODES, workers=2))
    assert len(parallel) == len(EPISODES)
    assert _key(serial) == _key(parallel)


def test_a_new_kind_of_job_runs_on_the_workers_unchanged():
    jobs = [HandOverHeight("lift_can", 1_000_000 + i) for i in range(3)]
    serial = sorted(executors.run("serial", SPEC, jobs))
    parallel = sorted(executors.run("processes", SPEC, jobs, workers=2))
    assert serial == parallel and len({h for _, h in serial}) == 3


def test_an_episode_job_needs_a_method():
    spec = WorkerSpec(sim="pybullet", method=None)
    with pytest.raises(RuntimeError, match="needs a worker built with a method"):
        list(executors.run("serial", spec, EPISODES[:1]))
