"""Per-task checks, parametrised over every registered task and every adapter, each task
under its suite's realism profile (the physical suite's tasks under the physical one)."""

import numpy as np
import pytest

from harness.bases.scripted import ScriptedReference
from harness.kernel.catalog import SIMS
from harness.kernel.geometry import Pose, norm
from harness.kernel.robot import IK_TOLERANCE, IKError, pose_error_vector
from harness.kernel.types import GRIPPER_MAX
from harness.runtime.episode.expert import ScriptedExpert
from harness.runtime.episode.protocol import eval_seed, load_realism, realism_of_task
from harness.runtime.episode.rollout import RolloutConfig, observe, run_episode, start_episode
from harness.runtime.episode.simulator import make_sim
from harness.tasks import TASKS
from harness.tasks.perception import estimate_size
from methods.reference import FrozenReference

TASK_NAMES = TASKS.names()
SIM_NAMES = SIMS.names()
CELLS = [(s, t) for s in SIM_NAMES for t in TASK_NAMES]

# (sim, task) cells that do not reach their targets yet, each with the reason; strict, so a
# fix shows up as an unexpected pass and this list has to be updated.
KNOWN_GAPS: dict[tuple[str, str], str] = {}


@pytest.fixture(scope="module")
def sim_for():
    """One adapter per (simulator, realism profile), shared by the module's tests."""
    made = {}

    def get(sim_name: str, task_name: str):
        profile = realism_of_task(task_name)
        if (sim_name, profile) not in made:
            made[(sim_name, profile)] = make_sim(sim_name, realism=load_realism(profile))
        return made[(sim_name, profile)]

    yield get
    for sim in made.values():
        sim.close()


@pytest.mark.parametrize("sim_name,task_name", CELLS)
@pytest.mark.slow
def test_expert_solves_a_few_seeds(sim_for, sim_name, task_name, request):
    reason = KNOWN_GAPS.get((sim_name, task_name))
    if reason:
        request.applymarker(pytest.mark.xfail(reason=reason, strict=True))
    sim, task = sim_for(sim_name, task_name), TASKS.get(task_name)()
    for seed in (1_000_000, 1_000_001):
        rec = run_episode(sim, task, ScriptedExpert(), ScriptedReference(), seed)
        assert rec.success, f"{task_name} seed {seed}: {rec.stop_reason} {rec.error or ''}"
        assert rec.steps < task.horizon


@pytest.mark.parametrize("sim_name,task_name", CELLS)
def test_reference_returns_chunks_and_is_blind_to_contact(sim_for, sim_name, task_name):
    sim, task = sim_for(sim_name, task_name), TASKS.get(task_name)()
    base, cfg = ScriptedReference(), RolloutConfig()
    ep = start_episode(sim, task, base, 1_000_000, cfg)
    obs = observe(sim, task, ep, privileged=True)
    chunk = base.act(obs)
    assert chunk.shape == (cfg.chunk_size, 7) and np.all(np.isfinite(chunk))
    # Same proprioception, the raw contacts gone: a contact-blind policy must not care.
    obs.contacts = {"left": [], "right": []}
    again = ScriptedReference()
    again.begin_episode(*_info(task, ep, sim), cfg.chunk_size)
    np.testing.assert_array_equal(again.act(obs), chunk)


@pytest.mark.parametrize("sim_name,task_name", CELLS)
def test_the_reference_believes_what_objects_reports_at_the_hand_over(sim_for, sim_name,
                                                                      task_name):
    """One perception model: the scripted base's beliefs are the scene estimate a
    non-privileged policy reads at the hand-over, body for body and size for size."""
    sim, task = sim_for(sim_name, task_name), TASKS.get(task_name)()
    base = ScriptedReference()
    ep = start_episode(sim, task, base, 1_000_002, RolloutConfig())
    obs = observe(sim, task, ep)
    assert obs.step == 0
    assert base.belief.same_as(obs.scene_estimate())
    np.testing.assert_array_equal(obs.objects(), base.belief.vector())
    assert set(base.belief.poses) == set(sim.state().bodies) - {"table"}
    assert set(base.belief.sizes) == set(task.perception.sizes)
    assert obs.objects().shape == (estimate_size(task),)
    if task.believed_in_hand(ep.params) is not None:  # held from the hand-over on
        assert task.held_in_hand(sim, ep) is not None


@pytest.mark.parametrize("sim_name,task_name", CELLS)
def test_judges_are_in_range_at_the_hand_over(sim_for, sim_name, task_name):
    sim, task = sim_for(sim_name, task_name), TASKS.get(task_name)()
    ep = task.reset(sim, 1_000_005)
    assert not task.success(sim, ep)
    assert task.early_stop(sim, ep) is None
    assert 0.0 <= task.progress(sim, ep) < 1.0


@pytest.mark.parametrize("sim_name,task_name", CELLS)
@pytest.mark.slow
def test_reference_fails_somewhere_and_succeeds_somewhere(sim_for, sim_name, task_name):
    """The reference must be neither hopeless nor perfect (the 100-seed figures are in
    docs/results/; this guards against a collapse): seeds run until it has both failed and
    succeeded, up to 64 (a task it solves one time in ten fails all 64 with p = 0.001)."""
    sim, task = sim_for(sim_name, task_name), TASKS.get(task_name)()
    outcomes: list[bool] = []
    for i in range(64):
        outcomes.append(run_episode(sim, task, FrozenReference(), ScriptedReference(),
                                    1_000_000 + i).success)
        if any(outcomes) and not all(outcomes):
            break
    assert any(outcomes) and not all(outcomes), outcomes


def _info(task, ep, sim):
    from harness.runtime.episode.method_api import Privileged
    from harness.runtime.episode.rollout import episode_info

    return episode_info(task), Privileged(task, ep, sim)


def test_every_task_is_in_a_suite():
    from harness.runtime.episode.protocol import load_suite, suite_names

    listed = {t for s in suite_names() for t in load_suite(s).tasks}
    assert listed == set(TASK_NAMES)
    assert len(load_suite("univtac").tasks) == 7 and len(load_suite("physical").tasks) == 3


# What the engine reads back of the grasp frame after a reset: the IK solves to
# IK_TOLERANCE in the adapter's own kinematics, and PhysX stores poses in float32 (read
# back within 1.6e-6 here; PyBullet 2.6e-7, MuJoCo 2e-8).
ENGINE_READ_TOLERANCE = 1e-5


@pytest.mark.parametrize("sim_name,task_name", CELLS)
def test_every_reset_reaches_its_grasp_pose(sim_for, sim_name, task_name, monkeypatch):
    """The reset IK meets its stated tolerance at every task's start, in every simulator,
    in the adapter's kinematics; and the engine's own reading of the grasp frame after the
    reset agrees with the pose asked."""
    import harness.kernel.sim as sim_module

    sim = sim_for(sim_name, task_name)
    solved, read = [], []
    reset_ik, reset_robot = sim_module.reset_ik, type(sim).reset_robot

    def checked_ik(at, target):
        q, iterations = reset_ik(at, target)
        solved.append(norm(pose_error_vector(target, at(q)[0])))
        return q, iterations

    def measured(self, ee_pose, opening=GRIPPER_MAX):
        reset_robot(self, ee_pose, opening)
        read.append(norm(pose_error_vector(ee_pose, self.state().robot.ee_pose)))

    monkeypatch.setattr(sim_module, "reset_ik", checked_ik)
    monkeypatch.setattr(type(sim), "reset_robot", measured)
    task = TASKS.get(task_name)()
    for i in range(3):
        task.reset(sim, eval_seed(0, i))
    assert len(solved) == len(read) == 3
    assert max(solved) < IK_TOLERANCE, solved
    assert max(read) < ENGINE_READ_TOLERANCE, read


def test_an_unreachable_start_fails_the_reset_naming_it(sim_for):
    sim = sim_for("pybullet", "lift_can")
    with pytest.raises(IKError, match=r"did not reach the grasp pose p=\[1.5, 0.0, 0.3\].*"
                                      r"within 1e-06: residual"):
        sim.reset_robot(Pose([1.5, 0.0, 0.3], [0.0, 1.0, 0.0, 0.0]))
