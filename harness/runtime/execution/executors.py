"""Executors: run jobs and yield their results as they finish (in any order).

serial: in this process. processes: local worker processes (spawned, so no parent state
such as a tracking client or an engine connection leaks into a worker); one simulator per
worker, reused across its jobs. Results never depend on which worker ran a job: each
episode starts from a freshly built engine.

ray: Ray actors (harness/runtime/execution/ray_pool.py). The multi-worker executors share one
scheduler with its fault handling (harness/runtime/execution/pool.py).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import traceback
from collections.abc import Iterable, Iterator
from multiprocessing.connection import Connection, wait
from typing import Any

from harness.kernel.registry import UnknownName
from harness.runtime.execution.jobs import Job
from harness.runtime.execution.pool import (
    BROKEN,
    DIED,
    DONE,
    RAISED,
    READY,
    UNBUILT,
    Faults,
    Pool,
    drive,
)
from harness.runtime.execution.worker import Worker, WorkerSpec

EXECUTORS = ("serial", "processes", "ray")


def default_workers() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def run_serial(spec: WorkerSpec, jobs: Iterable[Job]) -> Iterator[Any]:
    worker = Worker(spec)
    try:
        for job in jobs:
            yield worker(job)
    finally:
        worker.close()


def _failure(exc: Exception) -> str:
    return f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=8)}"


def _serve(spec: WorkerSpec, conn: Connection) -> None:
    """A worker process: build the worker once, then run each job the driver sends, each
    answer a pool report (kind, payload)."""
    try:
        worker = Worker(spec)
    except Exception as exc:  # nothing can run here: the driver stops with this
        conn.send((BROKEN, _failure(exc)))
        return
    conn.send((READY, None))  # built: a death from here on is a lost job, not a bug
    try:
        while (job := conn.recv()) is not None:
            try:
                conn.send((DONE, worker(job)))
            except Exception as exc:  # the job's own failure: the driver re-raises it
                conn.send((RAISED, _failure(exc)))
    finally:
        worker.close()


def _death(process: mp.Process) -> str:
    process.join(5)  # its sentinel can fire a moment before it can be reaped
    code = process.exitcode
    if code is not None and code < 0:
        try:
            return f"worker died (signal {signal.Signals(-code).name})"
        except ValueError:
            pass
    return f"worker died (exit code {code})"


class ProcessPool(Pool):
    """Spawned local processes over pipes."""

    def __init__(self, spec: WorkerSpec, n: int) -> None:
        self.spec, self.ctx = spec, mp.get_context("spawn")
        self.conns: list[Connection | None] = [None] * n
        self.procs: list[Any] = [None] * n
        self.ready = [False] * n

    def start(self, i: int) -> None:
        conn, child = self.ctx.Pipe()
        proc = self.ctx.Process(target=_serve, args=(self.spec, child), daemon=True)
        proc.start()
        child.close()
        self.conns[i], self.procs[i], self.ready[i] = conn, proc, False

    def give(self, i: int, job: Job) -> None:
        try:
            self.conns[i].send(job)
        except OSError:  # it died while idle: wait() reports the death, and the job lost
            pass

    def wait(self, busy: list[int], timeout: float | None) -> list[tuple[int, str, Any]]:
        ready = set(wait([self.conns[i] for i in busy] + [self.procs[i].sentinel for i in busy],
                         timeout))
        out = []
        for i in busy:
            if self.conns[i] in ready:
                try:
                    kind, payload = self.conns[i].recv()
                    self.ready[i] = self.ready[i] or kind == READY
                    out.append((i, kind, payload))
                    continue
                except (EOFError, OSError):  # it died, perhaps while answering
                    pass
            if self.conns[i] in ready or self.procs[i].sentinel in ready:
                # one that dies before it is built has run nothing (drive builds it again)
                out.append((i, DIED if self.ready[i] else UNBUILT,
                            _death(self.procs[i]) if self.ready[i] else
                            f"{_death(self.procs[i])} before it was built"))
        return out

    def kill(self, i: int) -> None:
        self.procs[i].kill()
        self.procs[i].join()
        self.conns[i].close()

    def close(self, i: int) -> None:
        try:
            self.conns[i].send(None)
        except OSError:
            pass
        self.procs[i].join(10)
        self.kill(i)  # only if it did not stop by itself


def run_processes(spec: WorkerSpec, jobs: Iterable[Job], workers: int,
                  faults: Faults | None = None) -> Iterator[Any]:
    return drive(ProcessPool(spec, workers), jobs, workers, faults or Faults())


def run_ray(spec: WorkerSpec, jobs: Iterable[Job], workers: int, faults: Faults | None = None,
            address: str | None = None) -> Iterator[Any]:
    from harness.runtime.execution.ray_pool import RayPool, start_ray, stop_ray

    started = start_ray(workers, address)
    try:
        yield from drive(RayPool(spec, workers), jobs, workers, faults or Faults())
    finally:
        if started:
            stop_ray()


def run(name: str, spec: WorkerSpec, jobs: Iterable[Job], workers: int | None = None,
        faults: Faults | None = None, address: str | None = None) -> Iterator[Any]:
    """Results of `jobs` on workers built from `spec`, as they finish (`address`: an
    existing Ray cluster, for executor=ray)."""
    if name == "serial":
        return run_serial(spec, jobs)
    if name not in EXECUTORS:
        raise UnknownName("executor", name, list(EXECUTORS))
    n = workers or default_workers()
    if n < 1:
        raise ValueError(f"executor.workers must be >= 1, got {n}")
    if name == "ray":
        return run_ray(spec, jobs, n, faults, address)
    return run_processes(spec, jobs, n, faults)
