"""The rollout loop: clipping, safety stops, errors as counted failures."""

import numpy as np
import pytest

from adapters.pybullet.adapter import PyBulletAdapter
from harness.rollout import RolloutConfig, clip_action, run_episode
from harness.tactile.descriptors import M_NAMES
from harness.tasks.lift_can import LiftCan
from methods.base import Method
from methods.reference import FrozenReference, ScriptedExpert


@pytest.fixture(scope="module")
def sim():
    s = PyBulletAdapter()
    yield s
    s.close()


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

    def act(self, obs, reference_chunk):
        return np.tile(self.action, (len(reference_chunk), 1))


class Raises(Method):
    name = "raises"

    def act(self, obs, reference_chunk):
        raise RuntimeError("policy server went away")


def test_nan_actions_end_the_episode_as_unsafe(sim):
    rec = run_episode(sim, LiftCan(), Constant([np.nan] * 7), 1_000_000)
    assert rec.stop_reason == "invalid_action" and rec.unsafe and not rec.success


def test_an_exception_is_a_counted_failure_not_a_crash(sim):
    rec = run_episode(sim, LiftCan(), Raises(), 1_000_000)
    assert rec.stop_reason == "error" and not rec.success
    assert "policy server went away" in rec.error


def test_oversized_actions_are_clipped_and_counted(sim):
    rec = run_episode(sim, LiftCan(), Constant([0, 0, 0.5, 0, 0, 0, 0.0]), 1_000_000)
    assert rec.clipped_actions > 0
    assert rec.steps >= 1


def test_opening_the_gripper_drops_the_can_and_is_unsafe(sim):
    rec = run_episode(sim, LiftCan(), Constant([0, 0, 0.02, 0, 0, 0, 0.039]), 1_000_000)
    assert rec.stop_reason == "dropped" and rec.unsafe


def test_episodes_are_pure_functions_of_the_seed(sim):
    a = run_episode(sim, LiftCan(), FrozenReference(), 1_000_003)
    run_episode(sim, LiftCan(), ScriptedExpert(), 1_000_004)  # something in between
    b = run_episode(sim, LiftCan(), FrozenReference(), 1_000_003)
    assert (a.success, a.stop_reason, a.steps, a.progress) == (b.success, b.stop_reason,
                                                               b.steps, b.progress)


class TouchRecorder(Method):
    """Follows the reference and keeps what touch said at each decision."""

    name = "touch_recorder"

    def __init__(self) -> None:
        super().__init__()
        self.m: list[np.ndarray] = []

    def act(self, obs, reference_chunk):
        self.m.append(obs.tactile.m)
        return reference_chunk


def test_observations_carry_both_pads_tactile_reading(sim):
    method = TouchRecorder()
    rec = run_episode(sim, LiftCan(), method, seed=1_000_000)
    assert rec.error is None and len(method.m) == rec.steps
    m = np.array(method.m)
    both = [M_NAMES.index("left/active"), M_NAMES.index("right/active")]
    assert (m[:, both] > 0).all(axis=1).any()  # the can is felt by both pads
