"""Restored-state branch groups: the outcome evidence EGM and RAM learn from.

A group starts from a rollout of the frozen base on a *training* seed: at a decision point
the full state is saved - the engine, the gel's springs, the task's episode record and the
base policy's own state. Decision points are the rollout's contact events
(harness.runtime.episode.events: the hand-over grasp, touch onset or loss, shear, load), several per
rollout, drawn from the seed's own stream - the moments where ViTaR decides at deployment
too; the older rule, `touching`, draws among the steps where both pads touch. For
every choice (the base, then each residual) the state is restored and checked, the choice
is applied to every action of one chunk (residual d added to the base's action), then the
base continues for up to 30 chunks, the branch capped at 70 chunks and at the task's
horizon. Each branch records outcome, progress, safety, marker-based contact retention and
the restoration check. Groups are plain data: saved, logged and reused without re-collection.
"""

from __future__ import annotations

import copy
import json
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from harness.kernel.chunk import ActionChunk, as_chunk
from harness.kernel.sim import SimAdapter
from harness.kernel.types import PADS, Observation
from harness.runtime.episode.base_api import BasePolicy
from harness.runtime.episode.events import ContactEvents, EventConfig
from harness.runtime.episode.rollout import Progress, RolloutConfig, execute, observe, start_episode
from harness.tasks.base import Task, task_rng

DECISION_RULES = ("contact_events", "touching")


@dataclass(frozen=True)
class GroupSpec:
    """The restored-state groups of one training rollout: `decisions` decision points of
    the base's run on `seed`, one group each (fewer if the run has fewer points)."""

    task: str
    index: int  # the rollout's index; its groups are index * decisions + j
    seed: int  # a training seed
    residuals: tuple[tuple[float, ...], ...]  # (K, 7) deltas d(u)
    intervention_chunks: int = 1
    continuation_chunks: int = 30
    max_chunks: int = 70
    decisions: int = 1
    rule: str = "touching"
    events: EventConfig = EventConfig()

    def __post_init__(self) -> None:
        if self.rule not in DECISION_RULES:
            raise ValueError(f"decision rule {self.rule!r} is not one of: "
                             f"{', '.join(DECISION_RULES)}")


@dataclass
class Decision:
    """What a method may see at the decision point (decision-time observations only)."""

    step: int  # policy steps since the hand-over
    horizon: int
    m: list[float]
    z: list[float]
    proprio: list[float]
    base_chunk: list[list[float]]  # the base's chunk at the decision
    gripper_command: float
    event: str = "touching"  # what made it a decision point
    scene: list[float] = field(default_factory=list)  # Observation.objects(): the estimate


@dataclass
class Branch:
    choice: int  # 0 = base, k = residual k - 1
    success: bool
    progress: float
    unsafe: bool
    stop_reason: str
    steps: int
    retention: float  # fraction of branch steps with markers active on both pads
    restore_error: float
    contact_match: bool


@dataclass
class BranchGroup:
    task: str
    index: int
    seed: int
    decision: Decision
    branches: list[Branch] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @staticmethod
    def from_dict(d: dict[str, Any]) -> "BranchGroup":
        return BranchGroup(d["task"], d["index"], d["seed"], Decision(**d["decision"]),
                           [Branch(**b) for b in d["branches"]])


def _touching(sim: SimAdapter) -> tuple[tuple[str, ...], ...]:
    return tuple(tuple(sorted({c.body for c in sim.contacts(pad)})) for pad in PADS)


def follow_base(sim: SimAdapter, task: Task, ep, base: BasePolicy, cfg: RolloutConfig,
                limit: int,
                before_step: Callable[[int, Observation, ActionChunk | np.ndarray], None]
                | None = None,
                seen: Callable[[int, Observation], None] | None = None) -> Progress:
    """Execute the base's first action per decision until `limit` steps or a stop;
    seen(step, obs) sees each observation before the base is asked (the state a decision
    point holds), before_step(step, obs, chunk) each decision before its action runs."""
    progress, stop = Progress(), None
    while progress.steps < limit and stop is None:
        obs = observe(sim, task, ep)
        if seen is not None:
            seen(progress.steps, obs)
        chunk = as_chunk(base.act(obs))  # lazy: most steps only run its first action
        if before_step is not None:
            before_step(progress.steps, obs, chunk)
        stop = execute(sim, task, ep, chunk[0], cfg, progress)
    return progress


def base_chunks(sim: SimAdapter, task: Task, base: BasePolicy, seed: int,
                cfg: RolloutConfig) -> list[tuple[list[list[float]], float]]:
    """(chunk, gripper command when it was made) for every decision of a base run."""
    ep = start_episode(sim, task, base, seed, cfg)
    out: list[tuple[list[list[float]], float]] = []
    follow_base(sim, task, ep, base, cfg, task.horizon,
                lambda _step, _obs, chunk: out.append((chunk.tolist(), float(sim.gripper_command))))
    return out


def _decision_test(sim: SimAdapter, task: Task, spec: GroupSpec
                   ) -> Callable[[Observation], str | None]:
    """The rule's test of each observation of a run, in order: what makes it a decision
    point (a contact event, "touching"), or None."""
    if spec.rule == "contact_events":
        events = ContactEvents(spec.events, task.decision_events)
        return lambda obs: events.update(lambda: obs.tactile.m)

    def touching(_obs: Observation) -> str | None:
        touch = _touching(sim)
        return "touching" if set(touch[0]) & set(touch[1]) else None
    return touching


def decision_points(sim: SimAdapter, task: Task, base: BasePolicy, spec: GroupSpec,
                    cfg: RolloutConfig) -> list[tuple[int, str]]:
    """The (step, event) decision points of the base's run on spec.seed, up to
    spec.decisions of them, drawn from the seed's own stream, in step order."""
    ep = start_episode(sim, task, base, spec.seed, cfg)
    eligible: list[tuple[int, str]] = []
    test = _decision_test(sim, task, spec)

    def note(step: int, obs: Observation) -> None:
        kind = test(obs)
        if kind:
            eligible.append((step, kind))

    progress = follow_base(sim, task, ep, base, cfg, task.horizon - 1, seen=note)
    return _draw(task, spec, eligible, progress.steps)


def _draw(task: Task, spec: GroupSpec, eligible: list[tuple[int, str]], steps: int
          ) -> list[tuple[int, str]]:
    """Up to spec.decisions of the eligible (step, event) points (any step if none is),
    drawn from the seed's own stream, in step order."""
    candidates = eligible or [(s, "any") for s in range(max(1, steps))]
    rng = task_rng(task.name, spec.seed, "decision")
    if spec.decisions == 1:  # one draw, as the rule has always made it
        return [candidates[int(rng.choice(len(candidates)))]]
    picked = rng.choice(len(candidates), size=min(spec.decisions, len(candidates)),
                        replace=False)
    return [candidates[i] for i in sorted(picked)]


def decision_states(sim: SimAdapter, task: Task, base: BasePolicy, spec: GroupSpec,
                    cfg: RolloutConfig) -> Iterator["DecisionState"]:
    """The decision points of decision_points, each as a held DecisionState, in step order
    (the caller enters each one; the generator releases what it still holds when closed).

    With the contact-event rule, one run of the base holds every event's state as it
    passes, and the drawn ones are used: the points are few, and running the base again
    from the reset to each one cost up to a sixth of a task's collection (put_bottle).
    The states are the same: an episode is a pure function of its seed, and every branch
    restores its state before it runs. The touching rule (a point at most steps) and a run
    with no event (any step may be drawn) reach each drawn point from the reset instead."""
    if spec.rule != "contact_events":
        for step, kind in decision_points(sim, task, base, spec, cfg):
            yield DecisionState(sim, task, base, spec, cfg, step, kind)
        return
    held: list[DecisionState] = []
    try:
        ep = start_episode(sim, task, base, spec.seed, cfg)
        test = _decision_test(sim, task, spec)

        def hold(step: int, obs: Observation) -> None:  # before the base is asked, as a replay
            kind = test(obs)
            if kind:
                held.append(DecisionState.here(sim, task, spec, cfg, step, obs, ep, base, kind))

        progress = follow_base(sim, task, ep, base, cfg, task.horizon - 1, seen=hold)
        eligible = [(state.steps, state.decision.event) for state in held]
        drawn = _draw(task, spec, eligible, progress.steps)
        if not held:  # no event: the drawn steps are reached from the reset
            for step, kind in drawn:
                yield DecisionState(sim, task, base, spec, cfg, step, kind)
            return
        for point in drawn:  # in step order, as held
            yield held[eligible.index(point)]
    finally:
        for state in held:
            state.__exit__()  # idempotent: a yielded state has usually been exited already


def collect_groups(sim: SimAdapter, task: Task, base: BasePolicy, spec: GroupSpec,
                   cfg: RolloutConfig) -> list[BranchGroup]:
    states = decision_states(sim, task, base, spec, cfg)
    try:
        return [_group(state, spec.index * spec.decisions + j) for j, state in enumerate(states)]
    finally:
        states.close()


def collect_group(sim: SimAdapter, task: Task, base: BasePolicy, spec: GroupSpec,
                  cfg: RolloutConfig, step: int, event: str, index: int) -> BranchGroup:
    """The group at `step` of the base's run on spec.seed: every choice from one state."""
    return _group(DecisionState(sim, task, base, spec, cfg, step, event), index)


def _group(state: "DecisionState", index: int) -> BranchGroup:
    with state:
        group = BranchGroup(state.task.name, index, state.spec.seed, state.decision)
        for k, delta in enumerate(state.choices(state.spec.residuals)):
            group.branches.append(state.branch(k, delta))
    return group


def repeat_group(sim: SimAdapter, task: Task, base: BasePolicy, spec: GroupSpec,
                 cfg: RolloutConfig, decision: Decision, index: int, repeats: int
                 ) -> list[BranchGroup]:
    """The group at a recorded decision, collected `repeats` times from the same restored
    state: repeat r under noise stream r (0: the streams it was collected with), its
    branches in an order drawn for (group, r) - the stability protocol's repetitions."""
    with DecisionState(sim, task, base, spec, cfg, decision.step, decision.event) as state:
        return state.repeated(state.choices(spec.residuals), repeats, "repeat", index)


class DecisionState:
    """A decision point of the base's run on spec.seed, held restorable: `branch` runs one
    choice from it (restored and checked first), as often as asked. Used as a context
    manager, so the snapshot and the base's forks are released."""

    def __init__(self, sim: SimAdapter, task: Task, base: BasePolicy, spec: GroupSpec,
                 cfg: RolloutConfig, step: int, event: str) -> None:
        """The point `step` of the base's run, reached from the reset."""
        ep = start_episode(sim, task, base, spec.seed, cfg)
        steps = follow_base(sim, task, ep, base, cfg, step).steps
        self._hold(sim, task, spec, cfg, steps, observe(sim, task, ep), ep, base, event)

    @classmethod
    def here(cls, sim: SimAdapter, task: Task, spec: GroupSpec, cfg: RolloutConfig,
             steps: int, obs: Observation, ep, base: BasePolicy, event: str
             ) -> "DecisionState":
        """The point a run of the base is at now (`obs` seen, the base not yet asked)."""
        state = cls.__new__(cls)
        state._hold(sim, task, spec, cfg, steps, obs, ep, base, event)
        return state

    def _hold(self, sim: SimAdapter, task: Task, spec: GroupSpec, cfg: RolloutConfig,
              steps: int, obs: Observation, ep, base: BasePolicy, event: str) -> None:
        self.sim, self.task, self.spec, self.cfg = sim, task, spec, cfg
        self.steps, self.obs = steps, obs
        self._saved = _fork(ep, base)  # episode and base state, restored with the engine
        probe = base.fork()  # forks are closed after use: a remote base's are server sessions
        self.decision = Decision(self.steps, task.horizon, self.obs.tactile.m.tolist(),
                                 self.obs.tactile.z.tolist(), self.obs.proprio().tolist(),
                                 np.asarray(probe.act(self.obs), dtype=float).tolist(),
                                 float(sim.gripper_command), event,
                                 self.obs.objects().tolist())
        probe.close()
        self._snap = sim.snapshot()
        self._before, self._touch = sim.state().pose_vector(), _touching(sim)
        self._budget = min(spec.max_chunks, spec.intervention_chunks + spec.continuation_chunks)
        self._open = True

    @staticmethod
    def choices(residuals) -> list[np.ndarray]:
        """The base (no residual) first, then each residual."""
        return [np.zeros(7)] + [np.asarray(d, dtype=float) for d in residuals]

    def branch(self, k: int, delta: np.ndarray) -> Branch:
        """Choice k (0 = base): delta added to every action of the intervention chunks,
        then the base continues."""
        self.sim.restore(self._snap)
        err = float(np.max(np.abs(self.sim.state().pose_vector() - self._before)))
        ep_k, base_k = _fork(*self._saved)
        try:
            return _run_branch(self.sim, self.task, ep_k, base_k, k, delta, self.spec,
                               self._budget, self.steps, self.cfg, err,
                               _touching(self.sim) == self._touch)
        finally:
            base_k.close()

    def repeated(self, deltas: list[np.ndarray], repeats: int, stream: str, index: int
                 ) -> list[BranchGroup]:
        """Every delta's branch, `repeats` times: repeat r under noise stream r (0: the
        usual streams), its branches in an order drawn from `stream` for (index, r); a
        group per repeat, branches in the deltas' order (choice k = delta k)."""
        out = []
        for r in range(repeats):
            order = task_rng(self.task.name, self.spec.seed, stream, index,
                             r).permutation(len(deltas))
            with self.sim.noise(r):
                ran = {int(k): self.branch(int(k), deltas[k]) for k in order}
            out.append(BranchGroup(self.task.name, index, self.spec.seed, self.decision,
                                   [ran[k] for k in range(len(deltas))]))
        return out

    def __enter__(self) -> "DecisionState":
        return self

    def __exit__(self, *_exc) -> None:
        if self._open:  # once: decision_states releases what its caller did not enter
            self._open = False
            self._saved[1].close()
            self.sim.release(self._snap)


def _fork(ep, base: BasePolicy) -> tuple[Any, BasePolicy]:
    """Copies of the episode record and the base, sharing what they shared (the scripted
    base holds the episode it started on)."""
    memo: dict[int, Any] = {}
    return copy.deepcopy(ep, memo), base.fork(memo)


def _run_branch(sim, task, ep, base, k, delta, spec, budget, start_step, cfg, err, match
                ) -> Branch:
    progress, stop, held = Progress(), None, 0
    limit = min(budget * cfg.chunk_size, task.horizon - start_step)
    intervention = spec.intervention_chunks * cfg.chunk_size
    while progress.steps < limit and stop is None:
        obs = observe(sim, task, ep)
        action = as_chunk(base.act(obs))[0]
        if progress.steps < intervention:
            action = action + delta
        stop = execute(sim, task, ep, action, cfg, progress)
        reading = sim.tactile_reading()  # m's `active` > 0 on both pads, without the rest of m
        held += int(all(reading[pad].markers_moved for pad in PADS))
    stop = stop or "horizon"
    return Branch(k, stop == "success", float(task.progress(sim, ep)),
                  stop not in ("success", "horizon"), stop, progress.steps,
                  held / max(1, progress.steps), err, bool(match))


def save_groups(groups: list[BranchGroup], path: Path, meta: dict[str, Any]) -> Path:
    """One JSON file: the groups with the configuration and seeds that made them."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps({"meta": meta, "groups": [g.to_dict() for g in groups]}))
    tmp.replace(path)
    return path


def load_groups(path: Path) -> tuple[list[BranchGroup], dict[str, Any]]:
    raw = json.loads(Path(path).read_text())
    return [BranchGroup.from_dict(g) for g in raw["groups"]], raw["meta"]
