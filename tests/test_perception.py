"""The perception model (harness/tasks/perception.py): one scene estimate per step, seeded,
with each task's declared errors, which the scripted base's beliefs are made from. (That
the base's belief equals `Observation.objects()` at the hand-over, for every task in every
simulator, is tests/test_tasks.py's.)"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

from harness.bases.scripted import ScriptedReference, ScriptedSettings
from harness.kernel.geometry import Pose, rotation_distance
from harness.runtime.episode.rollout import RolloutConfig, observe, start_episode
from harness.runtime.episode.simulator import make_sim
from harness.tasks import TASKS
from harness.tasks.base import Episode
from harness.tasks.perception import JITTER_ANGLE, JITTER_POSITION, estimate
from harness.tasks.pull_out_key import hand_yaw, wrap


@dataclass
class _Body:
    pose: Pose


@dataclass
class _State:
    bodies: dict


@dataclass
class _Robot:
    ee_pose: Pose


@dataclass
class _Contact:
    body: str


@dataclass
class StillScene:
    """Just what the estimator reads of a simulator: body poses, the hand, pad contacts."""

    bodies: dict[str, Pose]
    hand: Pose = field(default_factory=Pose)
    touching: tuple[str, ...] = ()

    def state(self) -> _State:
        return _State({n: _Body(p) for n, p in self.bodies.items()})

    def perceived_robot(self) -> _Robot:
        return _Robot(self.hand)

    def contacts(self, pad: str) -> list[_Contact]:
        return [_Contact(b) for b in self.touching]


def test_the_estimate_is_a_function_of_seed_and_step():
    task = TASKS.get("insert_tube")()
    scene = StillScene({"table": Pose(), "block": Pose([0.5, 0, 0.1]), "peg": Pose([0.5, 0, 0.2])})
    ep = Episode(task.name, 7, task.sample(np.random.default_rng(0)))
    a, b = estimate(scene, task, ep, 5), estimate(scene, task, ep, 5)
    assert a.same_as(b)  # a restored branch sees what the run it left saw
    assert set(a.poses) == {"block", "peg"}  # never the table
    later = estimate(scene, task, ep, 6)
    assert not a.same_as(later)  # fresh jitter every step ...
    moved = [np.linalg.norm(a.poses[n].p - later.poses[n].p) for n in a.poses]
    assert max(moved) < 10 * JITTER_POSITION  # ... and only jitter
    other = estimate(scene, task, Episode(task.name, 8, ep.params), 5)
    assert np.linalg.norm(other.poses["block"].p - a.poses["block"].p) > 1e-4  # its own bias
    v = a.vector()
    assert v.shape == (14,) and v[6] >= 0 and v[13] >= 0


def _bias_samples(task_name: str, body: str, seeds: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """Position (in the body's frame) and rotation-vector errors of `body`'s estimate over
    many episodes, for a still scene."""
    task = TASKS.get(task_name)()
    truth = Pose([0.5, 0.0, 0.1], [0.0, 0.0, np.sin(0.2), np.cos(0.2)])
    scene = StillScene({body: truth})
    dps, drs = [], []
    for seed in range(seeds):
        ep = Episode(task_name, seed, task.sample(np.random.default_rng(seed)))
        err = truth.inv() * estimate(scene, task, ep, 0).poses[body]
        dps.append(err.p)
        drs.append(err.rotation.as_rotvec())
    return np.array(dps), np.array(drs)


@pytest.mark.parametrize("task_name,body,axis,std", [
    ("insert_tube", "block", 0, 0.0025), ("insert_tube", "block", 1, 0.0025),
    ("insert_hole", "block", 0, 0.0035), ("insert_HDMI", "block", 1, 0.001),
    ("put_bottle", "shelf", 0, 0.02), ("wipe_board", "board", 2, 0.002)])
def test_a_declared_position_bias_has_its_size_and_other_axes_only_jitter(task_name, body,
                                                                          axis, std):
    dp, _ = _bias_samples(task_name, body)
    total = np.hypot(std, JITTER_POSITION)
    assert abs(dp[:, axis].std() / total - 1.0) < 0.15
    declared = {0, 1} if body == "block" else {axis}  # a hole's bias: in its plane
    for k in set(range(3)) - declared:
        assert dp[:, k].std() < 2 * JITTER_POSITION


@pytest.mark.parametrize("task_name,body,axis,std", [
    ("pull_out_key", "lock/key", 2, np.deg2rad(7.0)), ("insert_hole", "block", 1,
                                                        np.deg2rad(2.0)),
    ("insert_HDMI", "peg", 1, np.deg2rad(1.0))])
def test_a_declared_angle_bias_has_its_size(task_name, body, axis, std):
    _, dr = _bias_samples(task_name, body)
    assert abs(dr[:, axis].std() / np.hypot(std, JITTER_ANGLE) - 1.0) < 0.15


def test_a_misjudged_size_is_pulled_towards_its_nominal():
    task = TASKS.get("lift_can")()
    scene = StillScene({"can": Pose()})
    params = task.sample(np.random.default_rng(0))
    for d in (0.04, 0.06):
        got = [estimate(scene, task, Episode(task.name, s, dict(params, diameter=d)), 0)
               .sizes["diameter"] for s in range(300)]
        assert abs(np.mean(got) - (0.05 + 0.4 * (d - 0.05))) < 0.0006
        assert abs(np.std(got) - 0.003) < 0.0005


def test_a_board_tilt_is_not_seen():
    task = TASKS.get("wipe_board")()
    tilted = Pose([0.5, 0, 0.05], [np.sin(0.02), 0.0, 0.0, np.cos(0.02)])  # 2.3 deg about x
    scene = StillScene({"board": tilted})
    est = estimate(scene, task, Episode(task.name, 1, {}), 0, scale=0.0).poses["board"]
    assert np.allclose(est.axis(2), [0, 0, 1])  # believed level
    assert np.allclose(est.p, tilted.p)


def test_a_held_object_follows_the_hand_where_it_was_meant_to_be_grasped():
    task = TASKS.get("lift_can")()
    params = task.sample(np.random.default_rng(4))
    ep = Episode(task.name, 4, params)
    hand = Pose([0.4, 0.1, 0.2], [0.0, 1.0, 0.0, 0.0])
    true_can = Pose([0.9, 0.9, 0.9])  # wherever the engine has it: not seen in the hand
    held = StillScene({"can": true_can}, hand=hand, touching=("can",))
    est = estimate(held, task, ep, 0, scale=0.0).poses["can"]
    want = hand * task.believed_in_hand(params)
    assert np.allclose(est.p, want.p) and rotation_distance(est.q, want.q) < 1e-9
    loose = StillScene({"can": true_can}, hand=hand)  # out of the hand: seen where it is
    assert np.allclose(estimate(loose, task, ep, 0, scale=0.0).poses["can"].p, true_can.p)


def test_scale_zero_is_the_truth_and_a_larger_scale_a_larger_error():
    task = TASKS.get("put_bottle")()
    truth = Pose([0.6, 0.0, 0.0])
    scene = StillScene({"shelf": truth})
    errs = {}
    for k in (0.0, 1.0, 2.0):
        errs[k] = np.mean([abs(estimate(scene, task, Episode(task.name, s, {}), 0, k)
                               .poses["shelf"].p[0] - 0.6) for s in range(100)])
    assert errs[0.0] == 0.0 and errs[2.0] > 1.8 * errs[1.0]
    with pytest.raises(ValueError, match="perception_noise"):
        ScriptedSettings(perception_noise=-1.0)


@pytest.fixture(scope="module")
def pybullet():
    sim = make_sim("pybullet")
    yield sim
    sim.close()


def _reference(sim, task_name: str, seed: int, noise: float):
    task, base = TASKS.get(task_name)(), ScriptedReference(perception_noise=noise)
    ep = start_episode(sim, task, base, seed, RolloutConfig())
    return task, ep, base


@pytest.mark.parametrize("task_name", ["insert_tube", "insert_HDMI"])
def test_the_insertion_reference_aims_at_the_hole_it_believes(pybullet, task_name):
    task, ep, base = _reference(pybullet, task_name, 11, 1.0)
    assert base._script.hole is base.belief.poses["block"]
    off = task.hole(ep.params).inv().apply(base._script.hole.p)
    assert 1e-5 < np.linalg.norm(off[:2]) < 0.02
    task, ep, base = _reference(pybullet, task_name, 11, 0.0)
    assert np.linalg.norm(task.hole(ep.params).inv().apply(base._script.hole.p)) < 1e-6


def test_the_key_reference_turns_by_the_angle_it_believes(pybullet):
    errors = []
    for noise in (0.0, 1.0):
        task, ep, base = _reference(pybullet, "pull_out_key", 5, noise)
        hand = observe(pybullet, task, ep).robot.ee_pose
        believed = wrap(base._script.goal_yaw - hand_yaw(hand))
        errors.append(abs(believed - ep.params["turn"]))
    # the key frame's x is the bit: with an exact estimate the belief is the true turn
    # (to the pads' give at the hand-over), with the task's 7 degrees it is not
    assert errors[0] < np.deg2rad(1.0)
    assert errors[1] > errors[0]
