"""Branch groups from one run of the base: `decision_states` holds each contact event's state
as the run passes it, and the groups equal those made by reaching each drawn point from
the reset, where the engine's restore is exact (PyBullet, no compound shapes)."""

from __future__ import annotations

import numpy as np
import pytest

from harness.bases.scripted import ScriptedReference
from harness.runtime.episode.branches import (
    GroupSpec,
    collect_group,
    collect_groups,
    decision_points,
    decision_states,
)
from harness.runtime.episode.rollout import RolloutConfig
from harness.runtime.episode.simulator import make_sim
from harness.tasks import TASKS
from methods.vitar.dictionary import safety_bounds


class CountingBase(ScriptedReference):
    """The scripted reference with a state of its own that shapes its chunks (as a temporal
    ensemble does): each chunk's gripper is shifted by how often it was asked before."""

    def begin_episode(self, info, privileged, chunk_size) -> None:
        super().begin_episode(info, privileged, chunk_size)
        self.asked = 0

    def act(self, obs):
        chunk = np.array(super().act(obs), dtype=float)
        chunk[:, 6] += 1e-4 * self.asked
        self.asked += 1
        return chunk


@pytest.fixture(scope="module")
def sim():
    s = make_sim("pybullet")
    yield s
    s.close()


def spec(task: str, seed: int) -> GroupSpec:
    grip, lift = np.zeros(7), np.zeros(7)
    grip[6], lift[2] = -0.25 * safety_bounds()[6], 0.25 * safety_bounds()[2]
    return GroupSpec(task, 0, seed, (tuple(grip), tuple(lift)), continuation_chunks=4,
                     decisions=3, rule="contact_events")


@pytest.mark.parametrize("task,seed,base", [("lift_can", 1002, ScriptedReference),
                                            ("put_bottle", 1002, ScriptedReference),
                                            ("lift_can", 1002, CountingBase)])
def test_one_run_gives_the_groups_a_run_per_point_gives(sim, task, seed, base):
    t, cfg = TASKS.get(task)(), RolloutConfig()
    s = spec(task, seed)
    points = decision_points(sim, t, base(), s, cfg)
    assert len(points) > 1  # more than one point: the later ones are where the run is reused
    replayed = [collect_group(sim, t, base(), s, cfg, step, kind, j).to_dict()
                for j, (step, kind) in enumerate(points)]
    one_run = [g.to_dict() for g in collect_groups(sim, t, base(), s, cfg)]
    assert [(g["decision"]["step"], g["decision"]["event"]) for g in one_run] == points
    assert one_run == replayed


def test_every_held_state_is_released_whether_it_is_used_or_not(sim, monkeypatch):
    taken, released = [], []
    snapshot, release = sim.snapshot, sim.release
    monkeypatch.setattr(sim, "snapshot", lambda: taken.append(snapshot()) or taken[-1])
    monkeypatch.setattr(sim, "release", lambda snap: released.append(snap) or release(snap))
    t, cfg = TASKS.get("put_bottle")(), RolloutConfig()
    states = decision_states(sim, t, ScriptedReference(), spec("put_bottle", 1002), cfg)
    with next(states):  # the caller uses one state and stops
        pass
    states.close()
    assert len(taken) > 1 and sorted(map(id, released)) == sorted(map(id, taken))
