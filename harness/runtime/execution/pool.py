"""The scheduling every multi-worker executor shares: jobs handed to a pool of workers
one at a time, results yielded as they finish, and what happens to a lost job.

A worker that dies (a segfault, SIGKILL, the kernel's OOM killer) or a job that outlives
`Faults.job_timeout_s` costs only that job: the worker is replaced, the job is run again
`Faults.retries` times on a fresh one (at least `Job.retries_when_lost`: once for a job
whose loss has no record), and then it is recorded as lost through
`Job.failed` (an episode becomes an `error` record; other jobs raise JobFailed). A worker
lost with its machine (a Ray node that left the cluster) is no fault of its job: the job
runs again on another worker, untried, and a slot the smaller cluster has no room for is
retired. An
exception raised inside a job is the job's own business (an episode records it) and
propagates, with the worker's traceback, as JobError.
"""

from __future__ import annotations

import sys
import time
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Any

from harness.runtime.execution.jobs import Job


@dataclass(frozen=True)
class Faults:
    """What a lost job gets: `retries` more tries on a fresh worker, and a wall-clock limit
    per try, counted from when a built worker begins it (None: none; the serial executor
    cannot stop a running job, processes and Ray can)."""

    retries: int = 0
    job_timeout_s: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.retries, int) or isinstance(self.retries, bool) \
                or self.retries < 0:
            raise ValueError(f"executor.retries must be an integer >= 0, got {self.retries!r}")
        t = self.job_timeout_s
        if t is not None and (isinstance(t, bool) or not isinstance(t, (int, float)) or t <= 0):
            raise ValueError(f"executor.job_timeout_s must be a positive number of seconds "
                             f"or null, got {t!r}")


class JobError(RuntimeError):
    """A job raised inside its worker; the message carries the worker's traceback."""


# What a pool reports of a busy worker: the job's result, the job's own exception (text),
# the worker's death (reason), that the worker could not be built (text), or that it is
# built and has begun its job (the job's time limit counts from then).
DONE, RAISED, DIED, BROKEN, READY = "done", "raised", "died", "broken", "ready"
# A worker killed while it was being built (SIGKILL, the OOM killer) has run nothing: it
# is built again, and its job given to the new one, untried. Only a build that raises, or
# a slot whose worker dies unbuilt this many times in a row, stops the run.
UNBUILT = "unbuilt"
UNBUILT_LIMIT = 2
# A worker lost with its machine (a cluster node that left): the job was not at fault, so
# it runs again elsewhere without counting as a try.
LEFT = "left"


class Pool(ABC):
    """Worker i of n, each built once from the spec and given one job at a time."""

    @abstractmethod
    def start(self, i: int) -> None:
        """(Re)start worker i: a fresh one, built from the spec."""

    @abstractmethod
    def give(self, i: int, job: Job) -> None: ...

    @abstractmethod
    def wait(self, busy: list[int], timeout: float | None) -> list[tuple[int, str, Any]]:
        """(worker, DONE | RAISED | DIED | LEFT | BROKEN | UNBUILT | READY, payload) for busy
        workers that have news, after at most `timeout` seconds ([] when none has)."""

    @abstractmethod
    def kill(self, i: int) -> None: ...

    @abstractmethod
    def close(self, i: int) -> None:
        """Stop an idle worker cleanly (its engine and base are closed)."""

    def can_restart(self, i: int) -> bool:
        """Room for a fresh worker in slot i (a cluster that lost a node may have none: the
        slot is then retired, and the others go on)."""
        return True


def drive(pool: Pool, jobs: Iterable[Job], workers: int, faults: Faults,
          running: set[int] | None = None) -> Iterator[Any]:
    """Jobs over a pool's workers, results as they finish; a lost job (its worker died or
    it ran out of time) is retried on a fresh worker, then recorded by Job.failed.

    running: the slots whose workers are up from an earlier batch (a Session's). They are
    reused, the ones started here join them, and the idle ones are left running for the
    next batch. Without it, the workers are started for these jobs and stopped after."""
    todo: deque[tuple[Job, int]] = deque((j, 0) for j in jobs)
    n = min(workers, len(todo))
    held: list[tuple[Job, int, float] | None] = [None] * n  # (job, tries, started)
    unbuilt = [0] * n  # deaths before READY in a row, per slot
    retired: set[int] = set()  # slots whose worker died with no room for a new one
    own = running is None  # these workers are this batch's alone
    live = set() if running is None else running

    def bring_up(i: int) -> None:
        """A fresh worker in slot i, or the slot retired when there is no room for one."""
        if pool.can_restart(i):
            pool.start(i)
            live.add(i)
        else:
            retired.add(i)
            live.discard(i)

    try:
        for i in range(n):
            if i not in live:
                bring_up(i)
        while todo or any(held):
            if todo and all(i in retired for i in range(n)):
                raise JobError(f"no worker left for {len(todo)} job(s): every slot's worker "
                               f"died and there is no room for a new one")
            for i in range(n):
                if held[i] is None and todo and i not in retired:
                    job, tries = todo.popleft()
                    pool.give(i, job)
                    held[i] = (job, tries, time.monotonic())
            busy = [i for i in range(n) if held[i] is not None]
            timeout = None
            if faults.job_timeout_s is not None:
                first = min(held[i][2] for i in busy)
                timeout = max(0.0, first + faults.job_timeout_s - time.monotonic())
            news = pool.wait(busy, timeout)
            if not news and faults.job_timeout_s is not None:
                news = [(i, DIED, f"timed out after {faults.job_timeout_s:g} s") for i in busy
                        if time.monotonic() - held[i][2] >= faults.job_timeout_s]
            for i, kind, payload in news:
                job, tries, _ = held[i]
                if kind == READY:  # its build does not count against the job's time
                    held[i], unbuilt[i] = (job, tries, time.monotonic()), 0
                    continue
                held[i] = None
                if kind == BROKEN:
                    raise JobError(f"a worker could not start: {payload}")
                if kind == LEFT:
                    pool.kill(i)
                    bring_up(i)
                    print(f"worker {i}: {payload}; its job runs again on another",
                          file=sys.stderr, flush=True)
                    todo.appendleft((job, tries))
                    continue
                if kind == UNBUILT:
                    unbuilt[i] += 1
                    if unbuilt[i] >= UNBUILT_LIMIT:
                        raise JobError(f"a worker could not start: {payload} "
                                       f"({unbuilt[i]} times in a row)")
                    print(f"worker {i}: {payload}; building it again", file=sys.stderr,
                          flush=True)
                    pool.kill(i)
                    pool.start(i)
                    todo.appendleft((job, tries))  # it never started: not a try
                    continue
                if kind == RAISED:
                    raise JobError(f"{type(job).__name__} {job!r} raised in its worker: "
                                   f"{payload}")
                if kind == DONE:
                    yield payload
                    continue
                pool.kill(i)
                pool.start(i)  # a fresh worker for what is left
                if tries < max(faults.retries, job.retries_when_lost):
                    todo.appendleft((job, tries + 1))
                else:
                    yield job.failed(f"{payload}; tried {tries + 1} time(s)")
    finally:
        for i in sorted(live):
            if i < n and held[i] is not None:  # busy: its job is abandoned with it
                pool.kill(i)
                live.discard(i)
            elif own:
                pool.close(i)


class Session:
    """One pool's workers across successive batches of jobs (`run`), built once: spawning
    a worker and building its simulator costs a second or two, and a method's training
    hands the executor dozens of small batches. `close` stops them."""

    def __init__(self, pool: Pool, workers: int, faults: Faults) -> None:
        self.pool, self.workers, self.faults = pool, workers, faults
        self.running: set[int] = set()
        self._batch: Iterator[Any] | None = None

    def run(self, jobs: Iterable[Job]) -> Iterator[Any]:
        self._end_batch()
        self._batch = drive(self.pool, jobs, self.workers, self.faults, self.running)
        return self._batch

    def _end_batch(self) -> None:
        """A batch left unfinished gives its workers back: the busy ones are stopped."""
        if self._batch is not None:
            self._batch.close()  # type: ignore[attr-defined]  # a generator
            self._batch = None

    def close(self) -> None:
        self._end_batch()
        for i in sorted(self.running):
            self.pool.close(i)
        self.running.clear()
