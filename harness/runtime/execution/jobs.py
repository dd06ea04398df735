"""The work a worker runs. A job is plain, picklable data that knows how to run itself on a
worker (`run(ctx)`): episodes here, and whatever a method brings (ViTaR brings its branch
collection), so a new method adds jobs without touching the workers or the executors."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

from harness.kernel.sim import SimAdapter
from harness.kernel.types import EpisodeRecord, Observation
from harness.runtime.episode.base_api import BasePolicy
from harness.runtime.episode.method_api import Method
from harness.runtime.episode.rollout import RolloutConfig, run_episode
from harness.tasks import TASKS
from harness.tasks.base import Task


@dataclass
class WorkerContext:
    """What a job may use: the worker's simulator, base, method (if it was built with one),
    rollout limits, and the tasks by name."""

    sim: SimAdapter
    base: BasePolicy
    method: Method | None
    rollout: RolloutConfig
    tasks: dict[str, Task]

    def task(self, name: str) -> Task:
        if name not in self.tasks:
            self.tasks[name] = TASKS.get(name)()
        return self.tasks[name]


class SimCost:
    """What a job simulated: control steps and state restores on the worker's simulator,
    read around the job (`with SimCost(ctx.sim) as cost: ...; cost.steps`)."""

    def __init__(self, sim: SimAdapter) -> None:
        self.sim = sim
        self.steps = self.restores = 0

    def __enter__(self) -> "SimCost":
        self._at = (self.sim.steps_simulated, self.sim.restores_done)
        return self

    def __exit__(self, *exc: object) -> None:
        self.steps = self.sim.steps_simulated - self._at[0]
        self.restores = self.sim.restores_done - self._at[1]

    def as_dict(self) -> dict[str, int]:
        return {"sim_steps": self.steps, "restores": self.restores}


class Job(ABC):
    """One unit of work; its result goes back to the process that submitted it."""

    label: ClassVar[str] = "jobs"  # what a list of them is, for a progress line
    # Tries on a fresh worker after a loss, whatever executor.retries says. A job whose
    # loss has no record (training, branch collection) is a deterministic function of its
    # inputs: one more try gives what the lost one would have, where the loss would stop
    # the run. Jobs that record their loss (episodes) leave it to executor.retries.
    retries_when_lost: ClassVar[int] = 1
    # What its episodes are for (harness.runtime.episode.protocol.seed_use): a job that is
    # not an evaluation may not start an episode on an evaluation seed.
    seed_use: ClassVar[str] = "training"
    # Kept in the run folder as it finishes (harness.pipeline.kept_jobs), for a training
    # job whose loss a kill would make costly: a resumed run takes its result instead
    kept: ClassVar[bool] = False

    @abstractmethod
    def run(self, ctx: WorkerContext) -> Any: ...

    def failed(self, reason: str) -> Any:
        """The result of this job when its worker died or it ran out of time (`reason`
        says which). A job whose loss cannot be recorded raises; an episode becomes an
        `error` record, so a run loses only that episode."""
        raise JobFailed(f"{type(self).__name__} {self!r}: {reason}")


class JobFailed(RuntimeError):
    """A job was lost (its worker died, or it exceeded its time) and has no record of that."""


@dataclass(frozen=True)
class EpisodeJob(Job):
    """One evaluation episode of the worker's method on its base."""

    label: ClassVar[str] = "episodes"
    seed_use: ClassVar[str] = "evaluation"  # (a calibration's episodes are on their seeds)

    task: str
    index: int
    seed: int

    def run(self, ctx: WorkerContext) -> EpisodeRecord:
        return self.episode(ctx)

    retries_when_lost: ClassVar[int] = 0  # a lost episode is an error record

    def failed(self, reason: str) -> EpisodeRecord:
        return EpisodeRecord(self.task, self.index, self.seed, False, unsafe=False,
                             stop_reason="error", steps=0, progress=0.0, seconds=0.0,
                             error=reason)

    def episode(self, ctx: WorkerContext,
                watch: Callable[[Observation], None] | None = None) -> EpisodeRecord:
        """The episode on the worker; `watch` sees each decision's observation."""
        if ctx.method is None:
            raise RuntimeError("an episode job needs a worker built with a method")
        rec = run_episode(ctx.sim, ctx.task(self.task), ctx.method, ctx.base, self.seed,
                          ctx.rollout, watch=watch)
        rec.index = self.index
        return rec
