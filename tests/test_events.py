"""Contact events (harness.runtime.episode.events): which change of m fires which event, and the
refractory period; the same detector decides collection's points and deployment's."""

from __future__ import annotations

import numpy as np
import pytest

from harness.runtime.episode.events import ACTIVE, DX, LOAD, ContactEvents, EventConfig
from harness.tactile.descriptors import M_NAMES


def m_with(**changes: float) -> np.ndarray:
    m = np.zeros(len(M_NAMES))
    for name, value in changes.items():
        m[M_NAMES.index(name.replace("__", "/"))] = value
    return m


def test_the_first_observation_is_the_grasp_and_nothing_fires_on_a_steady_signal():
    ev = ContactEvents(EventConfig(refractory=1))
    steady = m_with(left__active=0.8, right__active=0.8)
    assert ev.update(steady) == "grasp"
    assert [ev.update(steady + 1e-3) for _ in range(10)] == [None] * 10


def test_each_kind_fires_on_its_own_channel_against_the_last_event():
    cfg = EventConfig(refractory=1)
    base = m_with(left__active=0.8, right__active=0.8)
    cases = {"touch_loss": {ACTIVE[1]: -0.3}, "touch_onset": {ACTIVE[0]: +0.2},
             "shear": {DX[0]: 0.5}, "load": {LOAD[1]: 0.05}}
    for kind, delta in cases.items():
        ev = ContactEvents(cfg)
        ev.update(base)
        m = base.copy()
        for col, d in delta.items():
            m[col] += d
        assert ev.update(m) == kind
        assert ev.update(m) is None  # measured against the m of the last event


def test_slow_build_up_fires_once_it_is_large_enough():
    ev = ContactEvents(EventConfig(refractory=1, shear_mm=0.3))
    m = m_with()
    ev.update(m)
    fired = []
    for _ in range(1, 10):  # 0.05 mm of creep per step
        m = m.copy()
        m[DX[0]] += 0.05
        fired.append(ev.update(m))
    assert fired.index("shear") == 5  # 6 x 0.05 = 0.3 mm since the grasp


def test_refractory_steps_suppress_a_second_event():
    ev = ContactEvents(EventConfig(refractory=4))
    m = m_with()
    assert ev.update(m) == "grasp"
    jump = m.copy()
    jump[DX[0]] += 1.0
    assert [ev.update(jump) for _ in range(4)] == [None, None, None, "shear"]



def test_kinds_it_does_not_decide_at_still_move_the_reference_point():
    ev = ContactEvents(EventConfig(refractory=1), decides_at=("shear",))
    m = m_with()
    assert ev.update(m) is None  # the grasp: an event, not a decision point here
    loaded = m.copy()
    loaded[LOAD[0]] += 0.05
    assert ev.update(loaded) is None  # a load event, measured against the grasp
    assert ev.update(loaded) is None  # ... and it moved the reference: nothing new
    sheared = loaded.copy()
    sheared[DX[1]] += 0.5
    assert ev.update(sheared) == "shear"


def test_an_unknown_decision_kind_is_refused_with_the_valid_ones():
    with pytest.raises(ValueError, match="'slip'.*grasp, touch_onset"):
        ContactEvents(decides_at=("grasp", "slip"))

def test_deployment_decides_exactly_at_the_collection_decision_points():
    """ViTaR asked at every step of an episode consults its models only at the contact
    events branch collection draws its decision points from (the same base run)."""
    from harness.bases.scripted import ScriptedReference
    from harness.runtime.episode.branches import GroupSpec, decision_points
    from harness.runtime.episode.rollout import RolloutConfig, run_episode
    from harness.runtime.episode.simulator import make_sim
    from harness.tasks import TASKS
    from methods.vitar.dictionary import safety_bounds
    from methods.vitar.method import ViTaR

    class AlwaysBase:  # a stand-in TaskPolicy that records when it is asked
        bounds = safety_bounds()

        def __init__(self) -> None:
            self.asked: list[int] = []

        def choose(self, x):
            self.asked.append(step[0])
            return 0, None

    step = [0]

    class Recording(ViTaR):
        def act(self, obs, base_chunk):
            step[0] = obs.step
            return super().act(obs, base_chunk)

    sim = make_sim("pybullet")
    try:
        for task_name, seed in (("lift_can", 1000), ("insert_tube", 1002)):
            task = TASKS.get(task_name)()
            spec = GroupSpec(task_name, 0, seed, (), decisions=1000, rule="contact_events")
            points = [s for s, _ in decision_points(sim, task, ScriptedReference(), spec,
                                                    RolloutConfig())]
            vitar, policy = Recording(), AlwaysBase()
            vitar._policies[task_name] = policy
            run_episode(sim, task, vitar, ScriptedReference(), seed)
            assert policy.asked == points and len(points) >= 2
    finally:
        sim.close()
