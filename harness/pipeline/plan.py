"""From a composed run config to a validated plan: every name checked against its registry,
every number against its range, the method's, the base's and the realism profile's settings
built once (cheap: nothing is loaded or trained), so a bad value stops the run before
anything is written."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from harness.kernel.catalog import BASES, METHODS, SIMS
from harness.kernel.realism import RealismProfile
from harness.kernel.registry import UnknownName
from harness.pipeline.lookup import mlflow_run
from harness.runtime.episode.base_api import BaseContext
from harness.runtime.episode.protocol import Suite, eval_seed
from harness.runtime.episode.rollout import RolloutConfig
from harness.runtime.execution import executors
from harness.runtime.execution.jobs import EpisodeJob
from harness.runtime.execution.pool import Faults
from harness.runtime.execution.worker import WorkerSpec
from harness.tasks import TASKS


class ConfigError(ValueError):
    """A bad value in the run's configuration (exit code 2, nothing written)."""


@dataclass(frozen=True)
class Plan:
    suite: Suite
    tasks: tuple[str, ...]
    episodes: int
    worker: WorkerSpec
    executor: str
    workers: int | None
    faults: Faults = Faults()
    address: str | None = None  # an existing Ray cluster (executor=ray)
    shard: tuple[int, int] | None = None  # (i, n): the episodes k with k % n == i

    def episode_jobs(self, seed: int) -> list[EpisodeJob]:
        """The run's episodes, task by task, index by index, on run seed `seed`'s starts;
        a shard's share of them (every n-th, from the i-th), or all of them unsharded."""
        every = [EpisodeJob(t, i, eval_seed(seed, i)) for t in self.tasks
                 for i in range(self.episodes)]
        if self.shard is None:
            return every
        i, n = self.shard
        return [e for k, e in enumerate(every) if k % n == i]

    def execute(self, spec: WorkerSpec, jobs: list) -> Iterator[Any]:
        """Jobs on workers built from `spec`, on this plan's executor, as they finish."""
        return executors.run(self.executor, spec, jobs, self.workers, self.faults,
                             self.address)

    def session(self, spec: WorkerSpec) -> executors.SerialSession | executors.Session:
        """Workers built from `spec` on this plan's executor, kept for successive batches
        (`run(jobs)`) until `close()`."""
        return executors.session(self.executor, spec, self.workers, self.faults, self.address)


def settings_of(node: dict[str, Any]) -> dict[str, Any]:
    """A group node's settings: everything but its name."""
    return {k: v for k, v in node.items() if k != "name"}


def _build(kind: str, registry, node: dict[str, Any]) -> None:
    try:
        registry.get(node["name"])(**settings_of(node))
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{kind} {node['name']}: {exc}") from exc


def _tasks(value: Any, suite: Suite) -> tuple[str, ...]:
    """null: the suite's tasks; else a non-empty list of distinct task names."""
    if value is None:
        return suite.tasks
    if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
        raise ConfigError(f"tasks must be a list of task names, e.g. tasks=[{suite.tasks[0]}], "
                          f"or null for the whole suite; got {value!r}")
    tasks = tuple(value)
    bad = [t for t in tasks if not isinstance(t, str)]
    if bad:
        raise ConfigError(f"tasks must be task names, got {bad[0]!r} in {list(tasks)}; "
                          f"valid: {', '.join(suite.tasks)}")
    if not tasks:
        raise ConfigError(f"tasks=[] names no task; give some of {', '.join(suite.tasks)}, "
                          f"or tasks=null for the whole suite")
    twice = sorted({t for t in tasks if tasks.count(t) > 1}, key=str)
    if twice:
        raise ConfigError(f"tasks names {', '.join(map(str, twice))} more than once: {list(tasks)}")
    return tasks


def parse_shard(value: Any) -> tuple[int, int] | None:
    """'i/n' -> (i, n) with 0 <= i < n; null -> None."""
    if value is None:
        return None
    i, sep, n = str(value).partition("/")
    if sep and i.strip().isdigit() and n.strip().isdigit() and 0 <= int(i) < int(n):
        return int(i), int(n)
    raise ConfigError(f"shard must be i/n with 0 <= i < n (e.g. shard=0/4), or null; got "
                      f"{value!r}")


def plan_run(cfg: dict[str, Any]) -> Plan:
    """Validate everything a run needs; raise ConfigError naming the bad value."""
    try:
        suite = Suite.from_dict(cfg["suite"])
        SIMS.check(cfg["sim"]["name"])
        METHODS.check(cfg["method"]["name"])
        BASES.check(cfg["base"]["name"])
        tasks = _tasks(cfg.get("tasks"), suite)
        for t in tasks:
            TASKS.check(t)
            if t not in suite.tasks:
                raise UnknownName(f"task of suite {suite.name!r}", t, list(suite.tasks))
        if cfg["executor"]["name"] not in executors.EXECUTORS:
            raise UnknownName("executor", cfg["executor"]["name"], list(executors.EXECUTORS))
    except UnknownName as exc:
        raise ConfigError(str(exc)) from exc
    episodes = cfg.get("episodes")
    if episodes is None:
        episodes = cfg["protocol"].get("episodes") or suite.episodes_per_task
    if not isinstance(episodes, int) or isinstance(episodes, bool) or episodes < 1:
        raise ConfigError(f"episodes must be a positive integer, got {episodes!r}")
    seed = cfg.get("seed")
    if not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"seed must be a non-negative integer, got {seed!r}")
    hz = cfg["sim"].get("control_hz")
    if isinstance(hz, bool) or not isinstance(hz, (int, float)) or hz <= 0:
        raise ConfigError(f"sim.control_hz must be a positive number, got {hz!r}")
    videos = cfg.get("videos", 0)
    if not isinstance(videos, int) or isinstance(videos, bool) or videos < 0:
        raise ConfigError(f"videos must be an integer >= 0 (per task, the first N successes "
                          f"and N failures; 0: none), got {videos!r}")
    workers = cfg["executor"].get("workers")
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise ConfigError(f"executor.workers must be a positive integer or null, got {workers!r}")
    try:
        faults = Faults(retries=cfg["executor"].get("retries", 0),
                        job_timeout_s=cfg["executor"].get("job_timeout_s"))
        RolloutConfig(**cfg["rollout"])
        realism = asdict(RealismProfile.from_dict(cfg["realism"]))
    except (TypeError, ValueError) as exc:
        raise ConfigError(str(exc)) from exc
    _build("method", METHODS, cfg["method"])
    _build("base", BASES, cfg["base"])
    worker = WorkerSpec(sim=cfg["sim"]["name"], control_hz=float(cfg["sim"]["control_hz"]),
                        engine=dict(cfg["sim"].get("engine") or {}),
                        method=cfg["method"]["name"], method_config=settings_of(cfg["method"]),
                        base=cfg["base"]["name"], base_config=settings_of(cfg["base"]),
                        rollout=dict(cfg["rollout"]), realism=realism)
    shard = parse_shard(cfg.get("shard"))
    address = cfg["executor"].get("address")
    if address is not None and not isinstance(address, str):
        raise ConfigError(f"executor.address must be a Ray address (ray://host:port, auto) "
                          f"or null, got {address!r}")
    return Plan(suite, tasks, episodes, worker, cfg["executor"]["name"], workers, faults,
                address, shard)


def name_variant(cfg: dict[str, Any]) -> None:
    """An ablation run without a variant name gets one from its non-default settings, so no
    ablation is ever logged as `default`."""
    if cfg.get("variant", "default") != "default":
        return
    cfg["variant"] = METHODS.get(cfg["method"]["name"]).variant_of(
        settings_of(cfg["method"])) or "default"


def prepare_base_config(base: str, config: dict[str, Any], tasks: tuple[str, ...], sim: str,
                        tracking_uri: str, cache_dir: Path) -> dict[str, Any]:
    """A base's settings as its workers (or a server) get them (BasePolicy.prepare: a
    learned base finds its models in the store and fetches them, once, here)."""
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri)
    ctx = BaseContext(tasks=tasks, sim=sim, client=client,
                      find_run=lambda ref: mlflow_run(client, ref), cache_dir=cache_dir)
    try:
        return BASES.get(base).prepare(dict(config), ctx)
    except ValueError as exc:  # UsageError is one too
        raise ConfigError(str(exc)) from exc


def prepare_base(plan: Plan, tracking_uri: str, cache_dir: Path) -> Plan:
    """The plan with the base's settings prepared for its workers."""
    config = prepare_base_config(plan.worker.base, plan.worker.base_config, plan.tasks,
                                 plan.worker.sim, tracking_uri, cache_dir)
    return replace(plan, worker=replace(plan.worker, base_config=config))
