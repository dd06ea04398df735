"""The rollout loop: clipping, safety stops, errors as counted failures, the injected base,
and what a method may see."""

import numpy as np
import pytest

from harness.bases.scripted import ScriptedReference
from harness.runtime.episode.base_api import BasePolicy
from harness.runtime.episode.expert import ScriptedExpert
from harness.runtime.episode.method_api import Method
from harness.runtime.episode.rollout import RolloutConfig, clip_action, run_episode
from harness.runtime.episode.simulator import make_sim
from harness.tactile.descriptors import M_NAMES
from harness.tasks.lift_can import LiftCan
from methods.reference import FrozenReference


@pytest.fixture(scope="module")
def sim():
    s = make_sim("pybullet")
    yield s
    s.close()


def episode(sim, method, seed=1_000_000, base=None):
    return run_episode(sim, LiftCan(), method, base or ScriptedReference(), seed)


def test_clip_action_bounds_each_component():
    cfg = RolloutConfig()
    a = clip_action([0.1, -0.1, 0.01, 0.5, -0.5, 0.1, 0.0], gripper_now=0.039, cfg=cfg)
    np.testing.assert_allclose(a, [0.03, -0.03, 0.01, 0.2, -0.2, 0.1, 0.019])
    assert clip_action([0, 0, 0, 0, 0, 0, 0.1], 0.035, cfg)[6] == pytest.approx(0.039)


def test_bad_rollout_config_is_refused():
    with pytest.raises(ValueError, match="open_loop_steps"):
        RolloutConfig(chunk_size=4, open_loop_steps=5)


class Constant(Method):
    name = "constant"

    def __init__(self, action):
        super().__init__()
        self.action = np.asarray(action, dtype=float)

    def act(self, obs, base_chunk):
        return np.tile(self.action, (len(base_chunk), 1))


class Raises(Method):
    name = "raises"

    def act(self, obs, base_chunk):
        raise RuntimeError("policy server went away")


def test_nan_actions_end_the_episode_as_unsafe(sim):
    rec = episode(sim, Constant([np.nan] * 7), 1_000_000)
    assert rec.stop_reason == "invalid_action" and rec.unsafe and not rec.success


def test_an_exception_is_a_counted_failure_not_a_crash(sim):
    rec = episode(sim, Raises(), 1_000_000)
    assert rec.stop_reason == "error" and not rec.success
    assert "policy server went away" in rec.error


def test_an_exception_in_a_simulator_step_costs_only_that_episode(sim, monkeypatch):
    before = episode(sim, FrozenReference(), 1_000_001)
    real_step, calls = sim.step, []

    def breaks_on_the_fifth(action):
        calls.append(1)
        if len(calls) == 5:
            raise RuntimeError("the engine lost its contact solver")
        return real_step(action)

    monkeypatch.setattr(sim, "step", breaks_on_the_fifth)
    rec = episode(sim, FrozenReference(), 1_000_000)
    assert rec.stop_reason == "error" and "lost its contact solver" in rec.error
    monkeypatch.undo()  # the same simulator, next episode: as if nothing had happened
    after = episode(sim, FrozenReference(), 1_000_001)
    assert (after.success, after.steps, after.progress) == (before.success, before.steps,
                                                            before.progress)


def test_oversized_actions_are_clipped_and_counted(sim):
    rec = episode(sim, Constant([0, 0, 0.5, 0, 0, 0, 0.0]))
    assert rec.clipped_actions > 0
    assert rec.steps >= 1


def test_opening_the_gripper_drops_the_can_and_is_unsafe(sim):
    rec = episode(sim, Constant([0, 0, 0.02, 0, 0, 0, 0.039]))
    assert rec.stop_reason == "dropped" and rec.unsafe


def test_episodes_are_pure_functions_of_the_seed(sim):
    a = episode(sim, FrozenReference(), 1_000_003)
    episode(sim, ScriptedExpert(), 1_000_004)  # something in between
    b = episode(sim, FrozenReference(), 1_000_003)
    assert (a.success, a.stop_reason, a.steps, a.progress) == (b.success, b.stop_reason,
                                                               b.steps, b.progress)


class TouchRecorder(Method):
    """Follows the reference and keeps what touch said at each decision."""

    name = "touch_recorder"

    def __init__(self) -> None:
        super().__init__()
        self.m: list[np.ndarray] = []

    def act(self, obs, base_chunk):
        self.m.append(obs.tactile.m)
        return base_chunk


def test_observations_carry_both_pads_tactile_reading(sim):
    method = TouchRecorder()
    rec = episode(sim, method)
    assert rec.error is None and len(method.m) == rec.steps
    m = np.array(method.m)
    both = [M_NAMES.index("left/active"), M_NAMES.index("right/active")]
    assert (m[:, both] > 0).all(axis=1).any()  # the can is felt by both pads


class HoldStill(BasePolicy):
    """A base that never moves: it stands where any other frozen policy would."""

    name = "hold_still"

    def begin_episode(self, info, privileged, chunk_size):
        self.chunk_size, self.seen = chunk_size, privileged

    def act(self, obs):
        return np.tile([0, 0, 0, 0, 0, 0, obs.robot.gripper_command], (self.chunk_size, 1))


def test_the_rollout_executes_the_base_it_is_given(sim):
    base = HoldStill()
    rec = episode(sim, FrozenReference(), base=base)
    assert rec.stop_reason == "horizon" and rec.steps == LiftCan.horizon and not rec.success
    assert base.seen is None  # not privileged: not handed the world
    # the same method on the scripted base lifts and turns the can; standing still does not
    assert episode(sim, FrozenReference()).progress > rec.progress + 0.2


class Spy(Method):
    """Records what it is given."""

    def __init__(self, privileged: bool) -> None:
        super().__init__()
        self.privileged, self.contacts, self.access = privileged, [], "not called"

    def begin_episode(self, info, privileged):
        self.info, self.access = info, privileged

    def act(self, obs, base_chunk):
        self.contacts.append(sum(len(v) for v in obs.contacts.values()))
        return base_chunk


def test_raw_contacts_and_the_world_only_for_privileged_methods(sim):
    blind, seeing = Spy(privileged=False), Spy(privileged=True)
    a, b = episode(sim, blind), episode(sim, seeing)
    assert (a.success, a.steps) == (b.success, b.steps)  # same episode, different views
    assert blind.access is None and not any(blind.contacts)
    assert seeing.access is not None and seeing.access.task.name == "lift_can"
    assert any(seeing.contacts)
    assert blind.info.task == "lift_can" and blind.info.horizon == LiftCan.horizon
