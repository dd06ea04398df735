"""The lazy action chunk (harness/kernel/chunk.py): a scripted policy's rule runs only for
the actions someone reads, and every read gives what an eager chunk would hold."""

import copy

import numpy as np
import pytest

from harness.bases.scripted import ScriptedReference
from harness.kernel.chunk import ActionChunk, StaleChunk
from harness.kernel.geometry import Pose
from harness.kernel.types import GRIPPER_MAX, Observation, RobotState
from harness.policies import ScriptedPolicy, predict
from harness.runtime.episode.rollout import RolloutConfig, check_chunk, run_episode
from harness.runtime.episode.simulator import make_sim
from harness.tasks.lift_bottle import LiftBottle
from methods.reference import FrozenReference


class Spiral(ScriptedPolicy):
    """A rule whose actions depend on the predicted pose: a roll-forward shows in them."""

    def __init__(self) -> None:
        super().__init__(chunk_size=8)
        self.calls = 0

    def rule(self, ee: Pose, gripper_command: float) -> np.ndarray:
        self.calls += 1
        return np.array([0.01 - ee.p[0] * 0.1, 0.002, -ee.p[1], 0.0, 0.0, 0.05,
                         gripper_command - 0.001])


def observation(x: float = 0.3) -> Observation:
    robot = RobotState(joint_positions=np.zeros(7), ee_pose=Pose([x, 0.0, 0.2]),
                       gripper_opening=0.02, gripper_command=0.02, pad_poses={})
    return Observation(step=0, instruction="", robot=robot, contacts={})


def eager(policy: ScriptedPolicy, obs: Observation) -> np.ndarray:
    """The chunk as it was computed before it was lazy: all H rules at once."""
    ee, grip, rows = obs.robot.ee_pose, obs.robot.gripper_command, []
    for _ in range(policy.chunk_size):
        a = policy.rule(ee, grip)
        rows.append(a)
        ee, grip = predict(ee, a), min(max(float(a[6]), 0.0), GRIPPER_MAX)
    return np.array(rows)


def test_the_rule_runs_only_for_the_actions_read():
    policy = Spiral()
    chunk = policy.act(observation())
    assert isinstance(chunk, ActionChunk) and len(chunk) == 8 and chunk.shape == (8, 7)
    assert policy.calls == 0
    chunk[0]
    assert policy.calls == 1
    chunk[:3]
    assert policy.calls == 3
    chunk[1]  # already computed: kept
    assert policy.calls == 3
    np.asarray(chunk)
    assert policy.calls == 8


def test_every_read_gives_what_the_eager_chunk_holds():
    expected = eager(Spiral(), observation())
    chunk = Spiral().act(observation())
    np.testing.assert_array_equal(chunk[0], expected[0])
    np.testing.assert_array_equal(chunk[:2], expected[:2])
    np.testing.assert_array_equal(chunk[-1], expected[-1])
    np.testing.assert_array_equal(np.asarray(chunk, dtype=float), expected)
    assert chunk.tolist() == expected.tolist()


def test_adding_a_residual_stays_lazy_and_adds_it_to_every_action():
    policy, delta = Spiral(), np.array([0.001, 0, 0, 0, 0, 0, -0.002])
    expected = eager(Spiral(), observation()) + delta
    summed = policy.act(observation()) + delta
    assert isinstance(summed, ActionChunk) and policy.calls == 0
    np.testing.assert_array_equal(summed[0], expected[0])
    assert policy.calls == 1
    np.testing.assert_array_equal(np.asarray(summed), expected)
    per_row = np.arange(56.0).reshape(8, 7) * 1e-4  # a whole chunk of changes: eager
    np.testing.assert_array_equal(Spiral().act(observation()) + per_row,
                                  eager(Spiral(), observation()) + per_row)


def test_a_chunk_read_after_the_next_decision_raises():
    policy = Spiral()
    old = policy.act(observation())
    old[0]
    policy.act(observation(0.31))
    np.testing.assert_array_equal(old[0], eager(Spiral(), observation())[0])  # kept: fine
    with pytest.raises(StaleChunk, match="after its policy made its next chunk"):
        np.asarray(old)


def test_a_copy_holds_the_actions_not_the_policy():
    policy = Spiral()
    chunk = policy.act(observation())
    copied = copy.deepcopy(chunk)
    assert isinstance(copied, np.ndarray)
    np.testing.assert_array_equal(copied, eager(Spiral(), observation()))


def test_the_rollout_computes_only_the_actions_it_executes():
    chunk = Spiral().act(observation())
    ran = check_chunk(chunk, RolloutConfig(open_loop_steps=2))
    assert ran.shape == (2, 7) and repr(chunk) == "ActionChunk(2 of 8 actions computed)"
    with pytest.raises(ValueError, match=r"shape \(8, 6\)"):
        check_chunk(np.zeros((8, 6)), RolloutConfig())


@pytest.mark.slow
def test_the_reference_runs_one_rule_per_step_and_the_same_episode():
    """Through a real episode: the frozen reference reads one action per step, and the
    episode is the one the eager chunk gives (every action forced before it runs)."""

    class Counted(ScriptedReference):
        rules = 0

        def begin_episode(self, info, privileged, chunk_size):
            super().begin_episode(info, privileged, chunk_size)
            rule = self._script.rule

            def counted(*args):
                self.rules += 1
                return rule(*args)
            self._script.rule = counted

    class Eager(ScriptedReference):
        def act(self, obs):
            return np.asarray(super().act(obs))

    sim, base = make_sim("pybullet"), Counted()
    try:
        lazy = run_episode(sim, LiftBottle(), FrozenReference(), base, 1_000_003)
        forced = run_episode(sim, LiftBottle(), FrozenReference(), Eager(), 1_000_003)
    finally:
        sim.close()
    assert lazy.error is None and lazy.steps > 20 and base.rules == lazy.steps
    assert (lazy.success, lazy.steps, lazy.stop_reason, lazy.progress) == \
        (forced.success, forced.steps, forced.stop_reason, forced.progress)
