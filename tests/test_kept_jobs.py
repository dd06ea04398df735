"""Kept training jobs: a result saved as it arrives is taken instead of a second run."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from harness.pipeline.kept_jobs import KeptJobs, job_key
from harness.runtime.execution.jobs import Job


@dataclass(frozen=True)
class Square(Job):
    kept: ClassVar[bool] = True
    x: float

    def run(self, ctx):
        return {"x": self.x, "y": self.x * self.x}


@dataclass(frozen=True)
class Plain(Job):
    x: float

    def run(self, ctx):
        return ("plain", self.x)


def serial(jobs):
    return (j.run(None) for j in jobs)


def test_a_jobs_key_is_its_class_and_every_field():
    assert job_key(Square(0.1)) == job_key(Square(0.1))
    assert job_key(Square(0.1)) != job_key(Square(0.1 + 1e-12))
    assert job_key(Square(2.0)) != job_key(Plain(2.0))


def test_kept_results_are_taken_and_the_rest_run(tmp_path):
    kept = KeptJobs(tmp_path / "jobs")
    ran: list[Job] = []

    def counted(jobs):
        ran.extend(jobs)
        return serial(jobs)

    first = list(kept.run([Square(1.0), Square(2.0)], counted))
    assert sorted(r["y"] for r in first) == [1.0, 4.0] and len(ran) == 2
    done, todo = kept.split([Square(1.0), Square(3.0)])
    assert done == [{"x": 1.0, "y": 1.0}] and todo == [Square(3.0)]
    # a batch with nothing to keep passes through as it is, and keeps nothing
    assert list(kept.run([Plain(5.0)], serial)) == [("plain", 5.0)]
    assert kept.split([Plain(5.0)]) == ([], [Plain(5.0)])
    assert len(list((tmp_path / "jobs").glob("*.pkl"))) == 2
