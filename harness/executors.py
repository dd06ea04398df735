"""Executors: run episode specs and yield records as they finish (in any order).

serial: in this process. processes: local worker processes (spawned, so no parent state
such as a tracking client or an engine connection leaks into a worker); one adapter per
worker, reused across its episodes. Results never depend on which worker ran an episode:
each episode starts from a freshly built engine.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

from harness.registry import UnknownName
from harness.types import EpisodeRecord
from harness.worker import EpisodeSpec, EpisodeWorker, WorkerSpec

EXECUTORS = ("serial", "processes")

_WORKER: EpisodeWorker | None = None


def _init_worker(spec: WorkerSpec) -> None:
    global _WORKER
    _WORKER = EpisodeWorker(spec)


def _run_in_worker(ep: EpisodeSpec) -> EpisodeRecord:
    assert _WORKER is not None, "worker not initialised"
    return _WORKER(ep)


def default_workers() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def run_serial(spec: WorkerSpec, episodes: Iterable[EpisodeSpec]) -> Iterator[EpisodeRecord]:
    worker = EpisodeWorker(spec)
    try:
        for ep in episodes:
            yield worker(ep)
    finally:
        worker.close()


def run_processes(spec: WorkerSpec, episodes: Iterable[EpisodeSpec],
                  workers: int) -> Iterator[EpisodeRecord]:
    todo = list(episodes)
    ctx = mp.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init_worker,
                             initargs=(spec,)) as pool:
        # Keep a bounded number in flight so a kill loses little and memory stays flat.
        pending, it = set(), iter(todo)
        for ep in it:
            pending.add(pool.submit(_run_in_worker, ep))
            if len(pending) >= 2 * workers:
                break
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                yield fut.result()
                nxt = next(it, None)
                if nxt is not None:
                    pending.add(pool.submit(_run_in_worker, nxt))


def run(name: str, spec: WorkerSpec, episodes: Iterable[EpisodeSpec],
        workers: int | None = None) -> Iterator[EpisodeRecord]:
    if name == "serial":
        return run_serial(spec, episodes)
    if name == "processes":
        n = workers or default_workers()
        if n < 1:
            raise ValueError(f"executor.workers must be >= 1, got {n}")
        return run_processes(spec, episodes, n)
    raise UnknownName("executor", name, list(EXECUTORS))
