"""The nightly gate's plan: which cells run, and how many episodes each needs.

A cell is one entry of conf/nightly.yaml (a method and its nightly-sized overrides) in one
simulator on one suite. An entry whose episodes are `power` (the reference and the scripted
expert, whose episodes are cheap) gets the fewest episodes per task that find the gate's
stated drops with its stated power (analysis/power.py):

- `drop_task` on any one task, at the first step of Holm's correction over the cell's
  2 x tasks tests (success and progress of every task): alpha / (2 x tasks);
- `drop_pooled` over the cell's pooled episodes, at alpha / 2 (the pool's two tests).

The churn assumed per task is the gate's `churn`, capped by what the accepted run's rate
allows: a task the accepted run always (or never) succeeded on cannot churn more than
2 x min(rate, 1 - rate) (the pool assumes the tasks' mean). So the expert, which succeeds
almost always, needs fewer episodes than the reference (its least reliable task decides).
A learned entry's episodes are fixed by the nightly's time budget; its report line says
which drop it could have found. The gate's settings may differ per simulator
(conf/nightly.yaml's gate_by_sim).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

import yaml

from analysis.power import detectable_drop, episodes_for
from harness.commandline.compose import UsageError
from harness.kernel.types import EpisodeRecord

POWER = "power"  # an entry's episodes sized by the gate


def nightly_plan() -> dict[str, Any]:
    """conf/nightly.yaml: the suites, the simulators, the gate and the entries."""
    text = resources.files("harness").joinpath("conf/nightly.yaml").read_text()
    return yaml.safe_load(text)


@dataclass(frozen=True)
class Gate:
    """What the night must be able to find: `drop_task` on one task and `drop_pooled` over
    a cell's tasks, each with probability `power`, assuming `churn`."""

    drop_task: float = 0.15
    drop_pooled: float = 0.05
    power: float = 0.8
    churn: float = 0.10
    budget_minutes: float = 20.0

    @staticmethod
    def from_plan(plan: dict[str, Any], overrides: dict[str, float] | None = None,
                  sim: str | None = None) -> "Gate":
        """The plan's gate, with its settings for `sim` (gate_by_sim) and then `overrides`
        (the command line's, for every simulator) over it."""
        by_sim = plan.get("gate_by_sim", {}).get(sim, {}) if sim else {}
        values = {**plan.get("gate", {}), **by_sim, **(overrides or {})}
        unknown = sorted(set(values) - set(Gate.__dataclass_fields__))
        if unknown:
            raise UsageError(f"unknown gate setting(s) {unknown}; valid: "
                             f"{', '.join(Gate.__dataclass_fields__)}")
        gate = Gate(**{k: float(v) for k, v in values.items()})
        for name in ("drop_task", "drop_pooled", "power"):
            v = getattr(gate, name)
            if not 0 < v < 1:
                raise UsageError(f"gate {name} must be in (0, 1), got {v}")
        if not 0 <= gate.churn < 1:
            raise UsageError(f"gate churn must be in [0, 1), got {gate.churn}")
        return gate

    def task_alpha(self, alpha: float, tasks: int) -> float:
        return alpha / (2 * tasks)

    def pooled_alpha(self, alpha: float) -> float:
        return alpha / 2


def task_churn(gate: Gate, records: list[EpisodeRecord] | None) -> float:
    """The churn a task can have: the gate's, capped by the accepted run's rate."""
    if not records:
        return gate.churn
    rate = sum(r.success for r in records) / len(records)
    return min(gate.churn, 2 * min(rate, 1 - rate))


def task_churns(gate: Gate, tasks: list[str],
                accepted: dict[str, list[EpisodeRecord]] | None) -> list[float]:
    accepted = accepted or {}
    return [task_churn(gate, accepted.get(t)) for t in tasks]


def powered_episodes(gate: Gate, tasks: list[str], alpha: float,
                     accepted: dict[str, list[EpisodeRecord]] | None = None) -> int:
    """Episodes per task for a `power` entry (the largest any task needs)."""
    churns = task_churns(gate, tasks, accepted)
    per_task = [episodes_for(gate.drop_task, c, gate.task_alpha(alpha, len(tasks)), gate.power)
                for c in churns]
    pooled = episodes_for(gate.drop_pooled, sum(churns) / len(churns),
                          gate.pooled_alpha(alpha), gate.power)
    return max(max(per_task), math.ceil(pooled / len(tasks)))


@dataclass
class Detectable:
    """The drops a cell's episodes find with the gate's power (None: none they would)."""

    episodes: int
    task: float | None
    pooled: float | None

    def describe(self) -> str:
        def pts(d: float | None) -> str:
            return "none" if d is None else f"{100 * d:.0f} pts"
        return f"{pts(self.task)} on a task, {pts(self.pooled)} pooled"


def detectable(gate: Gate, episodes: int, tasks: list[str], alpha: float,
               accepted: dict[str, list[EpisodeRecord]] | None = None) -> Detectable:
    """The drops `episodes` per task find: on the task that churns most, and pooled."""
    churns = task_churns(gate, tasks, accepted)
    return Detectable(episodes,
                      detectable_drop(episodes, max(churns),
                                      gate.task_alpha(alpha, len(tasks)), gate.power),
                      detectable_drop(episodes * len(tasks), sum(churns) / len(churns),
                                      gate.pooled_alpha(alpha), gate.power))


@dataclass
class Cell:
    sim: str
    suite: str
    entry: str
    spec: dict[str, Any] = field(repr=False)

    @property
    def key(self) -> str:
        """Its name in accepted.json and the report."""
        return f"{self.sim}/{self.suite}/{self.entry}"

    def run_name(self, stamp: str) -> str:
        return f"nightly__{self.entry}__{self.suite}__{self.sim}__{stamp}"


def night_cells(plan: dict[str, Any], sims: list[str] | None, suites: list[str] | None,
               entries: list[str] | None) -> list[Cell]:
    """Every (sim, suite, entry) asked for, simulator by simulator; an entry limited to
    some simulators or suites (its `sims`, `suites`) runs only in those."""
    cells = []
    for sim in sims or plan["sims"]:
        for suite in suites or plan["suites"]:
            for entry in entries or list(plan["entries"]):
                spec = plan["entries"][entry]
                if sim in spec.get("sims", plan["sims"]) and \
                        suite in spec.get("suites", plan["suites"]):
                    cells.append(Cell(sim, suite, entry, spec))
    return cells
