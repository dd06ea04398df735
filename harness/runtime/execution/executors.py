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
from harness.runtime.execution.parent_death import die_with_parent
from harness.runtime.execution.pool import (
    BROKEN,
    DIED,
    DONE,
    RAISED,
    READY,
    UNBUILT,
    Faults,
    Pool,
    Session,
)
from harness.runtime.execution.worker import Worker, WorkerSpec

EXECUTORS = ("serial", "processes", "ray")


def default_workers() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


class SerialSession:
    """The serial executor's workers: one, in this process, built at the first job and
    kept for every batch until close."""

    workers = 1  # jobs run at once

    def __init__(self, spec: WorkerSpec) -> None:
        self.spec, self.worker = spec, None

    def run(self, jobs: Iterable[Job]) -> Iterator[Any]:
        for job in jobs:
            if self.worker is None:
                self.worker = Worker(self.spec)
            yield self.worker(job)

    def close(self) -> None:
        if self.worker is not None:
            self.worker.close()
            self.worker = None


def _failure(exc: Exception) -> str:
    return f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=8)}"


def _serve(spec: WorkerSpec, conn: Connection, parent: int) -> None:
    """A worker process: build the worker once, then run each job the driver sends, each
    answer a pool report (kind, payload). It dies with the driver, however that dies."""
    die_with_parent(signal.SIGKILL, parent)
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
        proc = self.ctx.Process(target=_serve, args=(self.spec, child, os.getpid()),
                                daemon=True)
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


class RaySession(Session):
    """Ray actors for every batch; Ray itself is started here (unless `address` names a
    running cluster) and stopped at close."""

    def __init__(self, spec: WorkerSpec, workers: int | None, faults: Faults,
                 address: str | None) -> None:
        from harness.runtime.execution.ray_pool import RayPool, cluster_cpus, start_ray

        self.started_ray = start_ray(workers or default_workers(), address)
        if workers is None:  # a cluster's workers fill its CPUs; a local Ray has ours
            workers = max(1, cluster_cpus()) if address else default_workers()
        super().__init__(RayPool(spec, workers), workers, faults)

    def close(self) -> None:
        from harness.runtime.execution.ray_pool import stop_ray

        try:
            super().close()
            self.pool.report()  # type: ignore[attr-defined]
        finally:
            if self.started_ray:
                stop_ray()


def session(name: str, spec: WorkerSpec, workers: int | None = None,
            faults: Faults | None = None, address: str | None = None
            ) -> SerialSession | Session:
    """Workers built from `spec` on executor `name`, kept for successive batches of jobs:
    `session.run(jobs)` yields each batch's results as they finish, `session.close()` stops
    the workers (`address`: an existing Ray cluster, for executor=ray)."""
    n = _worker_count(name, workers)
    if name == "serial":
        return SerialSession(spec)
    if name == "ray":
        return RaySession(spec, workers, faults or Faults(), address)
    return Session(ProcessPool(spec, n), n, faults or Faults())


def _worker_count(name: str, workers: int | None) -> int:
    if name not in EXECUTORS:
        raise UnknownName("executor", name, list(EXECUTORS))
    n = 1 if name == "serial" else workers or default_workers()
    if n < 1:
        raise ValueError(f"executor.workers must be >= 1, got {n}")
    return n


def _once(name: str, spec: WorkerSpec, jobs: Iterable[Job], workers: int | None,
          faults: Faults | None, address: str | None) -> Iterator[Any]:
    opened = session(name, spec, workers, faults, address)
    try:
        yield from opened.run(jobs)
    finally:
        opened.close()


def run(name: str, spec: WorkerSpec, jobs: Iterable[Job], workers: int | None = None,
        faults: Faults | None = None, address: str | None = None) -> Iterator[Any]:
    """Results of `jobs` on workers built from `spec` for them alone, as they finish
    (`address`: an existing Ray cluster, for executor=ray). A bad executor name or worker
    count fails here; the workers start when the first result is asked for."""
    _worker_count(name, workers)
    return _once(name, spec, jobs, workers, faults, address)
