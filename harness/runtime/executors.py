"""Executors: run jobs and yield their results as they finish (in any order).

serial: in this process. processes: local worker processes (spawned, so no parent state
such as a tracking client or an engine connection leaks into a worker); one simulator per
worker, reused across its jobs. Results never depend on which worker ran a job: each
episode starts from a freshly built engine.
"""

from __future__ import annotations

import multiprocessing as mp
import multiprocessing.util as mp_util
import os
from collections.abc import Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any

from harness.kernel.registry import UnknownName
from harness.runtime.jobs import Job
from harness.runtime.worker import Worker, WorkerSpec

EXECUTORS = ("serial", "processes")

_WORKER: Worker | None = None


def _init_worker(spec: WorkerSpec) -> None:
    global _WORKER
    _WORKER = Worker(spec)
    # A pool's worker exits without atexit hooks; multiprocessing's finalizers do run, and
    # close the engine and the base (a remote base's server session with it).
    mp_util.Finalize(None, _WORKER.close, exitpriority=10)


def _run_in_worker(job: Job) -> Any:
    assert _WORKER is not None, "worker not initialised"
    return _WORKER(job)


def default_workers() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def run_serial(spec: WorkerSpec, jobs: Iterable[Job]) -> Iterator[Any]:
    worker = Worker(spec)
    try:
        for job in jobs:
            yield worker(job)
    finally:
        worker.close()


def run_processes(spec: WorkerSpec, jobs: Iterable[Job], workers: int) -> Iterator[Any]:
    todo = list(jobs)
    ctx = mp.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init_worker,
                             initargs=(spec,)) as pool:
        # Keep a bounded number in flight so a kill loses little and memory stays flat.
        pending, it = set(), iter(todo)
        for job in it:
            pending.add(pool.submit(_run_in_worker, job))
            if len(pending) >= 2 * workers:
                break
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                yield fut.result()
                nxt = next(it, None)
                if nxt is not None:
                    pending.add(pool.submit(_run_in_worker, nxt))


def run(name: str, spec: WorkerSpec, jobs: Iterable[Job],
        workers: int | None = None) -> Iterator[Any]:
    """Results of `jobs` on workers built from `spec`, as they finish."""
    if name == "serial":
        return run_serial(spec, jobs)
    if name == "processes":
        n = workers or default_workers()
        if n < 1:
            raise ValueError(f"executor.workers must be >= 1, got {n}")
        return run_processes(spec, jobs, n)
    raise UnknownName("executor", name, list(EXECUTORS))
