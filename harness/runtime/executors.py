"""Executors: run jobs and yield their results as they finish (in any order).

serial: in this process. processes: local worker processes (spawned, so no parent state
such as a tracking client or an engine connection leaks into a worker); one simulator per
worker, reused across its jobs. Results never depend on which worker ran a job: each
episode starts from a freshly built engine.

A worker process that dies (a segfault, SIGKILL, the kernel's OOM killer) or a job that
outlives `Faults.job_timeout_s` costs only that job: the worker is replaced, the job is
run again `Faults.retries` times on a fresh one, and then it is recorded as lost through
`Job.failed` (an episode becomes an `error` record; other jobs raise JobFailed). An
exception raised inside a job is the job's own business (an episode records it) and
propagates as it always has.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import time
import traceback
from collections import deque
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any

from harness.kernel.registry import UnknownName
from harness.runtime.jobs import Job
from harness.runtime.worker import Worker, WorkerSpec

EXECUTORS = ("serial", "processes")


@dataclass(frozen=True)
class Faults:
    """What a lost job gets: `retries` more tries on a fresh worker, and a wall-clock limit
    per try (None: none; only the process executor can stop a running job)."""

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


def default_workers() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def run_serial(spec: WorkerSpec, jobs: Iterable[Job]) -> Iterator[Any]:
    worker = Worker(spec)
    try:
        for job in jobs:
            yield worker(job)
    finally:
        worker.close()


def _serve(spec: WorkerSpec, conn: Connection) -> None:
    """A worker process: build the worker once, then run what the driver sends."""
    try:
        worker = Worker(spec)
    except Exception as exc:  # nothing can run here: the driver stops with this
        conn.send((None, False, f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=8)}"))
        return
    try:
        while True:
            msg = conn.recv()
            if msg is None:
                return
            jid, job = msg
            try:
                conn.send((jid, True, worker(job)))
            except Exception as exc:  # the job's own failure: the driver re-raises it
                conn.send((jid, False, f"{type(exc).__name__}: {exc}\n"
                                       f"{traceback.format_exc(limit=8)}"))
    finally:
        worker.close()


def _death(process: mp.Process) -> str:
    code = process.exitcode
    if code is not None and code < 0:
        try:
            return f"worker died (signal {signal.Signals(-code).name})"
        except ValueError:
            pass
    return f"worker died (exit code {code})"


class _Slot:
    """One worker process and the job it holds (if any)."""

    def __init__(self, ctx, spec: WorkerSpec) -> None:
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=_serve, args=(spec, child), daemon=True)
        self.process.start()
        child.close()
        self.job: tuple[int, Job, int] | None = None  # (id, job, tries so far)
        self.started = 0.0

    def give(self, jid: int, job: Job, tries: int) -> None:
        self.job, self.started = (jid, job, tries), time.monotonic()
        self.conn.send((jid, job))

    def stop(self, kill: bool = False) -> None:
        if self.process.is_alive() and not kill:
            try:
                self.conn.send(None)
            except OSError:
                pass
            self.process.join(10)
        if self.process.is_alive():
            self.process.kill()
        self.process.join()
        self.conn.close()


def run_processes(spec: WorkerSpec, jobs: Iterable[Job], workers: int,
                  faults: Faults = Faults()) -> Iterator[Any]:
    ctx = mp.get_context("spawn")
    todo: deque[tuple[int, Job, int]] = deque((i, j, 0) for i, j in enumerate(jobs))
    slots = [_Slot(ctx, spec) for _ in range(min(workers, len(todo)))]
    try:
        while todo or any(s.job for s in slots):
            for s in slots:
                if s.job is None and todo:
                    s.give(*todo.popleft())
            busy = [s for s in slots if s.job is not None]
            timeout = None
            if faults.job_timeout_s is not None:
                timeout = max(0.0, min(s.started for s in busy) + faults.job_timeout_s
                              - time.monotonic())
            ready = set(wait([s.conn for s in busy] + [s.process.sentinel for s in busy],
                             timeout))
            for i, s in enumerate(slots):
                if s.job is None:
                    continue
                jid, job, tries = s.job
                if s.conn in ready:
                    try:
                        got, ok, result = s.conn.recv()
                    except (EOFError, OSError):  # it died while answering
                        got, result = -1, None
                    if got is None and result is not None:
                        raise JobError(f"a worker could not start: {result}")
                    if got == jid:
                        s.job = None
                        if not ok:
                            raise JobError(f"{type(job).__name__} {job!r} raised in its "
                                           f"worker: {result}")
                        yield result
                        continue
                if s.process.sentinel in ready or s.conn in ready:
                    reason = _death(s.process)
                elif (faults.job_timeout_s is not None
                      and time.monotonic() - s.started >= faults.job_timeout_s):
                    reason = f"timed out after {faults.job_timeout_s:g} s"
                else:
                    continue
                s.job = None
                s.stop(kill=True)
                slots[i] = _Slot(ctx, spec)  # a fresh worker for what is left
                if tries < faults.retries:
                    todo.appendleft((jid, job, tries + 1))
                else:
                    yield job.failed(f"{reason}; tried {tries + 1} time(s)")
    finally:
        for s in slots:
            s.stop(kill=any(x.job for x in slots))


def run(name: str, spec: WorkerSpec, jobs: Iterable[Job],
        workers: int | None = None, faults: Faults = Faults()) -> Iterator[Any]:
    """Results of `jobs` on workers built from `spec`, as they finish."""
    if name == "serial":
        return run_serial(spec, jobs)
    if name == "processes":
        n = workers or default_workers()
        if n < 1:
            raise ValueError(f"executor.workers must be >= 1, got {n}")
        return run_processes(spec, jobs, n, faults)
    raise UnknownName("executor", name, list(EXECUTORS))
