"""`executor=ray`: the workers as Ray actors, each one simulator built once, on a local Ray
the harness starts (bound to 127.0.0.1, usage stats and dashboard off) or on an existing
cluster (`executor.address=ray://host:10001`, `host:6379` or `auto`). On a cluster the
workers fill its CPUs unless `executor.workers` says how many. The driver still writes the
journal and MLflow alone; actors only return results. When a node leaves, the jobs its
actors held are run again on the others (the scheduler's lost-job rule), and a slot the
smaller cluster has no CPU for is retired instead of waiting for one. At the end the run's
log says how many jobs each node ran. Ray is an optional extra (`pip install -e '.[ray]'`),
imported only here.
"""

from __future__ import annotations

import os
import sys
from collections import Counter
from typing import Any

from harness.runtime.execution.jobs import Job
from harness.runtime.execution.pool import BROKEN, DIED, DONE, LEFT, RAISED, Pool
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

            def node(self) -> str:
                return ray.get_runtime_context().get_node_id()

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
        host = address.removeprefix("ray://").rpartition(":")[0]
        if host in ("127.0.0.1", "localhost"):
            _join_loopback_cluster(address)
        else:
            ray.init(address=address, log_to_driver=False, logging_level="ERROR")
    else:
        # "local": a Ray of its own, never one found running here (ray start, a test's
        # cluster), which a bare init would join
        ray.init(address="local", num_cpus=workers, include_dashboard=False,
                 log_to_driver=False, logging_level="ERROR", _node_ip_address="127.0.0.1")
    return True


def _join_loopback_cluster(address: str) -> None:
    """Join a cluster whose nodes are bound to 127.0.0.1. Ray rewrites a loopback address
    to the machine's outward one before connecting (so that other machines could reach
    it), where nothing of this cluster listens; its own switch for clusters without other
    machines (ray_constants.ENABLE_RAY_CLUSTER, off on macOS and Windows) keeps it, and is
    turned off for this one call. The driver's node is then the loopback one."""
    import ray
    from ray._private import ray_constants

    before = ray_constants.ENABLE_RAY_CLUSTER
    ray_constants.ENABLE_RAY_CLUSTER = False
    try:
        ray.init(address=address, log_to_driver=False, logging_level="ERROR",
                 _node_ip_address="127.0.0.1")
    finally:
        ray_constants.ENABLE_RAY_CLUSTER = before


def cluster_cpus() -> int:
    """The CPUs of the cluster's live nodes."""
    import ray

    return int(ray.cluster_resources().get("CPU", 0))


def stop_ray() -> None:
    import ray

    ray.shutdown()


class RayPool(Pool):
    """The scheduler's Pool over Ray actors."""

    def __init__(self, spec: WorkerSpec, n: int) -> None:
        self.spec = spec
        self.actors: list[Any] = [None] * n
        self.refs: list[Any] = [None] * n
        self.node_of: list[Any] = [None] * n  # each actor's node id (a ref until known)
        self.jobs_per_node: Counter[str] = Counter()

    def start(self, i: int) -> None:
        self.actors[i] = _actor_class().remote(self.spec)
        self.node_of[i] = self.actors[i].node.remote()

    def can_restart(self, i: int) -> bool:
        """A CPU for a new actor in slot i, beside the other live ones."""
        others = sum(a is not None for j, a in enumerate(self.actors) if j != i)
        return cluster_cpus() >= others + 1

    def _node_left(self, i: int, grace_s: float = 2.0) -> bool:
        """Whether worker i's node is no longer alive in the cluster (False if unknown).
        The cluster may learn of the node's death a moment after the driver learns of its
        actor's: it is asked again for `grace_s` before the death counts as the job's."""
        import time

        import ray

        try:
            node = self._node(i, timeout=1)
        except Exception:  # the actor died before it said where it ran
            return False
        deadline = time.monotonic() + grace_s
        while any(n["NodeID"] == node and n["Alive"] for n in ray.nodes()):
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.2)
        return True

    def _node(self, i: int, timeout: float | None = None) -> str:
        import ray

        if not isinstance(self.node_of[i], str):
            self.node_of[i] = ray.get(self.node_of[i], timeout=timeout)
        return self.node_of[i]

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
                self.jobs_per_node[self._node(i)] += 1
            except (RayActorError, WorkerCrashedError) as exc:
                text = str(exc)
                reason = f"({type(exc).__name__}: {text.strip().splitlines()[0][:200]})"
                if self._node_left(i):
                    out.append((i, LEFT, f"worker lost with its node {self.node_of[i][:8]} "
                                         f"{reason}"))
                elif "creation task" in text:
                    out.append((i, BROKEN, text))
                else:
                    out.append((i, DIED, f"worker died {reason}"))
            except RayTaskError as exc:
                out.append((i, RAISED, str(exc)))
        return out

    def kill(self, i: int) -> None:
        import ray

        ray.kill(self.actors[i], no_restart=True)
        self.actors[i] = None

    def close(self, i: int) -> None:
        import ray

        try:
            ray.get(self.actors[i].close.remote(), timeout=30)
        except Exception:  # a worker that cannot close is killed all the same
            pass
        self.kill(i)

    def report(self) -> None:
        """How many jobs each node ran (the run's log)."""
        if self.jobs_per_node:
            counts = ", ".join(f"{node[:8]} {n}" for node, n in
                               sorted(self.jobs_per_node.items()))
            print(f"ray: {sum(self.jobs_per_node.values())} jobs on "
                  f"{len(self.jobs_per_node)} node(s): {counts}", file=sys.stderr, flush=True)
