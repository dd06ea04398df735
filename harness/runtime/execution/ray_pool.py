"""`executor=ray`: the workers as Ray actors, each one simulator built once, on a local Ray
the harness starts (bound to 127.0.0.1, usage stats and dashboard off) or on an existing
cluster (`executor.address=ray://host:10001` or `auto`). The driver still writes the
journal and MLflow alone; actors only return results. Ray is an optional extra
(`pip install -e '.[ray]'`), imported only here.
"""

from __future__ import annotations

import os
from typing import Any

from harness.runtime.execution.jobs import Job
from harness.runtime.execution.pool import BROKEN, DIED, DONE, RAISED, Pool
from harness.runtime.execution.worker import Worker, WorkerSpec

_ACTOR = None


def _actor_class():
    """The actor class, made once Ray is imported (the module imports without Ray)."""
    global _ACTOR
    if _ACTOR is None:
        import ray

        @ray.remote(num_cpus=1, max_restarts=0, max_task_retries=0)
        class RayWorker:
            def __init__(self, spec: WorkerSpec) -> None:
                self.worker = Worker(spec)

            def run(self, job: Job) -> Any:
                return self.worker(job)

            def close(self) -> None:
                self.worker.close()

        _ACTOR = RayWorker
    return _ACTOR


def start_ray(workers: int, address: str | None) -> bool:
    """Connect to `address`, or start a local Ray of `workers` CPUs; True if this call
    started (and so must shut down) Ray."""
    try:
        import ray
    except ImportError as exc:
        raise RuntimeError("executor=ray needs Ray: pip install -e '.[ray]'") from exc
    if ray.is_initialized():
        return False
    os.environ["RAY_USAGE_STATS_ENABLED"] = "0"  # never phone home
    if address:
        ray.init(address=address, log_to_driver=False, logging_level="ERROR")
    else:
        ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False,
                 logging_level="ERROR", _node_ip_address="127.0.0.1")
    return True


def stop_ray() -> None:
    import ray

    ray.shutdown()


class RayPool(Pool):
    """The scheduler's Pool over Ray actors."""

    def __init__(self, spec: WorkerSpec, n: int) -> None:
        self.spec = spec
        self.actors: list[Any] = [None] * n
        self.refs: list[Any] = [None] * n

    def start(self, i: int) -> None:
        self.actors[i] = _actor_class().remote(self.spec)

    def give(self, i: int, job: Job) -> None:
        self.refs[i] = self.actors[i].run.remote(job)

    def wait(self, busy: list[int], timeout: float | None) -> list[tuple[int, str, Any]]:
        import ray
        from ray.exceptions import RayActorError, RayTaskError, WorkerCrashedError

        refs = {self.refs[i].hex(): i for i in busy}
        ready, _ = ray.wait([self.refs[i] for i in busy], num_returns=1, timeout=timeout)
        if ready:  # and whatever else is done by now
            ready, _ = ray.wait([self.refs[i] for i in busy], num_returns=len(busy), timeout=0)
        out = []
        for ref in ready:
            i = refs[ref.hex()]
            try:
                out.append((i, DONE, ray.get(ref)))
            except (RayActorError, WorkerCrashedError) as exc:
                text = str(exc)
                kind = BROKEN if "creation task" in text else DIED
                out.append((i, kind, f"worker died ({type(exc).__name__}: "
                                     f"{text.strip().splitlines()[0][:200]})"
                            if kind == DIED else text))
            except RayTaskError as exc:
                out.append((i, RAISED, str(exc)))
        return out

    def kill(self, i: int) -> None:
        import ray

        ray.kill(self.actors[i], no_restart=True)

    def close(self, i: int) -> None:
        import ray

        try:
            ray.get(self.actors[i].close.remote(), timeout=30)
        except Exception:  # a worker that cannot close is killed all the same
            pass
        ray.kill(self.actors[i], no_restart=True)
