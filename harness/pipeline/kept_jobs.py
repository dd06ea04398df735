"""A training job's result kept in the run folder as it arrives, so that a killed run's
resume takes it instead of training again: a task's whole training (ACT's 3000 gradient
steps, an RL baseline's budget) is the unit a kill would otherwise lose.

Only jobs that say so (`Job.kept`) are kept: their results are what the method needs
whole (weights as bytes, curves) and a deterministic function of the job, so a kept result
is the one a second run of the job would give. Each is a pickle under `folder`, named by
a digest of the job (its class and every field), written atomically.
"""

from __future__ import annotations

import hashlib
import os
import pickle
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from harness.runtime.execution.jobs import Job, WorkerContext


def job_key(job: Job) -> str:
    """The digest of what the job is: its class and its fields (a frozen dataclass's repr
    lists them all, floats exactly)."""
    text = f"{type(job).__module__}.{type(job).__qualname__}:{job!r}"
    return hashlib.sha256(text.encode()).hexdigest()[:24]


@dataclass(frozen=True)
class KeyedJob(Job):
    """A job that answers with its key beside its result, since results come back in any
    order; the pool sees the inner job's retries and seed use."""

    job: Job
    key: str

    @property
    def retries_when_lost(self) -> int:  # type: ignore[override]
        return self.job.retries_when_lost

    @property
    def seed_use(self) -> str:  # type: ignore[override]
        return self.job.seed_use

    def run(self, ctx: WorkerContext) -> tuple[str, Any]:
        return self.key, self.job.run(ctx)

    def failed(self, reason: str) -> Any:
        return self.key, self.job.failed(reason)


class KeptJobs:
    """The kept results of one run's training jobs, in `folder`."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.reused = 0  # kept results handed over instead of a run of their job

    def _path(self, key: str) -> Path:
        return self.folder / f"{key}.pkl"

    def split(self, jobs: list[Job]) -> tuple[list[Any], list[Job]]:
        """(the kept results of jobs finished before, the jobs still to run)."""
        done, todo = [], []
        for job in jobs:
            path = self._path(job_key(job)) if getattr(job, "kept", False) else None
            if path is not None and path.exists():
                done.append(pickle.loads(path.read_bytes()))
                self.reused += 1
            else:
                todo.append(job)
        return done, todo

    def run(self, jobs: list[Job], run: Callable[[list[Job]], Iterable[Any]]) -> Iterator[Any]:
        """`run(jobs)`'s results, each kept job's saved as it arrives."""
        if not any(getattr(j, "kept", False) for j in jobs):
            yield from run(jobs)  # nothing to keep: the jobs as they are
            return
        keyed = [KeyedJob(j, job_key(j)) for j in jobs]
        kept = {k.key for k, j in zip(keyed, jobs) if getattr(j, "kept", False)}
        for key, result in run(keyed):
            if key in kept:
                self.keep(key, result)
            yield result

    def keep(self, key: str, result: Any) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        tmp = self._path(key).with_suffix(".tmp")
        tmp.write_bytes(pickle.dumps(result))
        os.replace(tmp, self._path(key))
