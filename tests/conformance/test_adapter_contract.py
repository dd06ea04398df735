"""The simulator contract (harness/kernel/sim.py), checked for every registered adapter.

A new simulator is a new adapter package plus passing this file. Tolerances that an engine
cannot meet exactly (restore mid-grasp) are stated per adapter and the achieved error is
printed.
"""

from __future__ import annotations

import numpy as np
import pytest

from harness.checks.adapter_checks import (
    BLOCK_HALF,
    GRASP_DOWN,
    block_scene,
    grasp_block,
    restore_error,
)
from harness.kernel.catalog import SIMS
from harness.kernel.geometry import Pose, rotation_distance
from harness.kernel.types import GRIPPER_MAX
from harness.runtime.episode.simulator import make_sim
from harness.tasks import TASKS

# Max pose-vector error after restore + 20 replayed steps, per adapter (adapter READMEs).
RESTORE_TOLERANCE = {"pybullet": 1e-9, "maniskill": 1e-4, "robosuite": 1e-9}


def _lift_actions(n: int = 20) -> list[np.ndarray]:
    return [np.array([0.0, 0.0, 0.004, 0.0, 0.0, 0.01 * (-1) ** k, 0.01]) for k in range(n)]


def test_restore_then_replay_reproduces_the_trajectory(adapter):
    err = restore_error(adapter)
    print(f"{adapter.name}: max pose-vector error after restore + 20 steps = {err:.3e}")
    assert err <= RESTORE_TOLERANCE.get(adapter.name, 1e-3)


def test_same_actions_give_the_same_trajectory(adapter):
    runs = []
    for _ in range(2):
        grasp_block(adapter)
        for a in _lift_actions(10):
            adapter.step(a)
        runs.append(adapter.state().pose_vector())
    np.testing.assert_array_equal(runs[0], runs[1])


def test_closed_grasp_touches_both_pads(adapter):
    grasp_block(adapter)
    for pad in ("left", "right"):
        contacts = [c for c in adapter.contacts(pad) if c.body == "block"]
        assert contacts, f"no contact on the {pad} pad"
        load = sum(c.normal_force for c in contacts)
        assert 5.0 < load < 100.0, f"{pad} pad load {load:.1f} N"
        for c in contacts:  # pad frame: z out of the gel, towards the object
            assert c.normal[2] > 0.9
            assert abs(c.point[2]) < 2e-3 and abs(c.point[0]) < 0.02
            assert c.tangential_motion.shape == (2,)


def test_no_contact_when_open_in_free_space(adapter):
    adapter.load_scene(block_scene())
    adapter.reset_robot(Pose([0.4, 0.2, 0.3], GRASP_DOWN), GRIPPER_MAX)
    adapter.hold(2)
    assert adapter.contacts("left") == [] and adapter.contacts("right") == []


def test_gripper_sign_convention(adapter):
    """Command = absolute opening per finger in m; larger opens; 0 closes."""
    adapter.load_scene(block_scene())
    adapter.reset_robot(Pose([0.4, 0.2, 0.3], GRASP_DOWN), GRIPPER_MAX)
    for target in (0.02, 0.0, 0.035):
        for _ in range(10):
            adapter.step([0, 0, 0, 0, 0, 0, target])
        assert abs(adapter.state().robot.gripper_opening - target) < 2e-3, target
    left, right = (adapter.state().robot.pad_poses[p].p for p in ("left", "right"))
    assert np.linalg.norm(left - right) == pytest.approx(2 * 0.035, abs=3e-3)


def test_delta_ee_moves_the_grasp_frame_by_the_command(adapter):
    adapter.load_scene(block_scene())
    start = Pose([0.45, 0.0, 0.25], GRASP_DOWN)
    adapter.reset_robot(start, GRIPPER_MAX)
    adapter.hold(3)
    before = adapter.state().robot.ee_pose
    for _ in range(5):
        adapter.step([0.01, -0.005, 0.004, 0.0, 0.0, 0.05, GRIPPER_MAX])
    adapter.hold(3)
    after = adapter.state().robot.ee_pose
    np.testing.assert_allclose(after.p - before.p, [0.05, -0.025, 0.02], atol=3e-3)
    assert rotation_distance(before.q, after.q) == pytest.approx(0.25, abs=0.02)
    # the rotation is about world z (a yaw): the approach axis stays pointing down
    assert after.axis(2)[2] < -0.99


def test_reset_robot_reaches_the_pose(adapter):
    adapter.load_scene(block_scene())
    target = Pose([0.55, -0.1, 0.2], GRASP_DOWN)
    adapter.reset_robot(target, GRIPPER_MAX)
    ee = adapter.state().robot.ee_pose
    assert np.linalg.norm(ee.p - target.p) < 1e-4
    assert rotation_distance(ee.q, target.q) < 1e-3


def test_non_finite_or_misshapen_actions_are_refused(adapter):
    adapter.load_scene(block_scene())
    with pytest.raises(ValueError, match="non-finite"):
        adapter.step([0, 0, np.nan, 0, 0, 0, 0.02])
    with pytest.raises(ValueError, match="7 numbers"):
        adapter.step([0, 0, 0])


def test_tangential_motion_follows_an_object_dragged_along_the_pad(adapter):
    """Lift a block held loosely: it slides towards the fingertips (+x of both pads)."""
    grasp_block(adapter, opening=0.0197, steps=6)  # ~0.6 N a pad: mu 0.8 cannot hold 0.2 kg
    adapter.step([0, 0, 0.01, 0, 0, 0, 0.0197])
    moved = [c.tangential_motion for pad in ("left", "right") for c in adapter.contacts(pad)
             if c.body == "block"]
    assert moved, "the block left the pads entirely"
    mean = np.mean(moved, axis=0)
    assert mean[0] > 1e-3, f"pad-frame motion {mean} should point along +x (to the tip)"


def test_bodies_are_reported_with_their_scene_names(adapter):
    adapter.load_scene(block_scene())
    state = adapter.state()
    assert set(state.bodies) == {"table", "block"}
    assert state.bodies["block"].pose.p[2] == pytest.approx(BLOCK_HALF, abs=2e-3)


@pytest.mark.parametrize("camera", ["head", "wrist"])
def test_cameras_return_images_of_the_asked_size(adapter, camera):
    grasp_block(adapter)
    img = adapter.render(camera, 64, 48)
    assert img.shape == (48, 64, 3) and img.dtype == np.uint8
    assert img.std() > 5.0, "image is blank"
    with pytest.raises(ValueError, match="valid"):
        adapter.render("ceiling", 8, 8)


def test_cameras_turn_with_their_up_vector(adapter):
    """A camera rolled 90 deg about its viewing axis sees the picture turned 90 deg: the
    wrist camera turns with the hand in every engine (MuJoCo's free camera cannot roll, so
    the adapter must not use one)."""
    adapter.load_scene(block_scene())
    adapter.reset_robot(Pose([0.3, -0.3, 0.5], GRASP_DOWN), GRIPPER_MAX)
    eye, target = np.array([0.5, 0.0, 0.45]), np.array([0.53, 0.04, 0.0])  # block off-centre
    img = [adapter._render_view(eye, target, up, 60.0, 64, 64).astype(float)
           for up in (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))]
    same = np.abs(img[1] - img[0]).mean()
    turned = min(np.abs(img[1] - np.rot90(img[0], k)).mean() for k in (1, 3))
    assert turned < 0.5 * same, f"rolled view differs by {same:.1f}, turned by {turned:.1f}"


def test_engine_settings_are_its_dataclass_and_unknown_ones_are_named():
    for name in SIMS.names():
        fields = sorted(f for f in SIMS.settings(name).__dataclass_fields__)
        with pytest.raises(ValueError, match=f"unknown {name} engine settings \\['bogus'\\]"):
            make_sim(name, engine={"bogus": 1})
        assert "physics_hz" in fields


def test_adapter_packages_register_without_importing_their_engine():
    import subprocess
    import sys

    code = ("import sys; from harness.kernel.catalog import SIMS; SIMS.names(); "
            "print(sorted(m for m in ('pybullet', 'sapien', 'mujoco', 'robosuite', 'torch') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"


@pytest.mark.parametrize("task_name", TASKS.names())
def test_seeds_reproduce_resets(adapter, task_name):
    task = TASKS.get(task_name)()
    a = (task.reset(adapter, 1_000_001), adapter.state().pose_vector())
    b = (task.reset(adapter, 1_000_001), adapter.state().pose_vector())
    c = (task.reset(adapter, 1_000_002), adapter.state().pose_vector())
    assert a[0].params == b[0].params
    np.testing.assert_array_equal(a[1], b[1])
    assert a[0].params != c[0].params


def test_tangential_forces_hold_up_a_lifted_object(adapter):
    """Force on the object by the pads (where the engine reports it): summed in the world,
    the friction of a still, lifted block balances its weight."""
    grasp_block(adapter)
    for _ in range(5):
        adapter.step([0, 0, 0.01, 0, 0, 0, 0.01])
    adapter.hold(5)
    state = adapter.state()
    contacts = [(pad, c) for pad in ("left", "right") for c in adapter.contacts(pad)]
    if any(c.tangential_force is None for _, c in contacts):
        pytest.skip(f"{adapter.name} reports normal forces only")
    total = np.zeros(3)
    for pad, c in contacts:
        total += state.robot.pad_poses[pad].rotate([*c.tangential_force, 0.0])
    weight = 0.2 * 9.81
    assert total[2] == pytest.approx(weight, rel=0.15)
    assert np.linalg.norm(total[:2]) < 0.2 * weight


def test_articulated_joint_limits_and_friction(adapter):
    """A lever on a revolute joint: without friction gravity swings it to its limit; with
    enough joint friction it stays where it was built."""
    from harness.kernel.scene import Articulation, Link, Scene, Shape
    from harness.kernel.scene import Box as B
    from harness.tasks.base import TABLE

    def lever(friction: float) -> Scene:
        arm = Link("arm", (Shape(B((0.08, 0.01, 0.01)), Pose([0.08, 0.0, 0.0])),), mass=0.2,
                   parent="base", joint_type="revolute", joint_pose=Pose([0.0, 0.0, 0.0]),
                   axis=(0.0, 1.0, 0.0), limits=(-0.5, 0.5), friction=friction)
        post = Articulation("lever", (Shape(B((0.01, 0.01, 0.1)), Pose([0, 0, -0.1])),),
                            Pose([0.5, 0.3, 0.25]), (arm,))
        return Scene(bodies=(TABLE,), articulations=(post,))

    adapter.load_scene(lever(friction=0.0))
    adapter.reset_robot(Pose([0.3, -0.2, 0.4], GRASP_DOWN), GRIPPER_MAX)
    adapter.hold(20)
    q = adapter.state().joints["lever/arm"]
    assert q == pytest.approx(0.5, abs=0.03), f"free lever should fall to its limit, q={q}"
    adapter.load_scene(lever(friction=5.0))
    adapter.reset_robot(Pose([0.3, -0.2, 0.4], GRASP_DOWN), GRIPPER_MAX)
    adapter.hold(20)
    assert abs(adapter.state().joints["lever/arm"]) < 0.01
    assert "lever/arm" in adapter.state().bodies  # links are bodies for contacts and poses


def test_mesh_bodies_collide(adapter, tmp_path):
    """A mesh the project writes itself (an 8-vertex box) rests on the table."""
    from harness.kernel.scene import Body, Mesh, Scene, Shape
    from harness.tasks.base import TABLE

    h = 0.02
    verts = [(x, y, z) for x in (-h, h) for y in (-h, h) for z in (-h, h)]
    faces = [(1, 3, 4, 2), (5, 6, 8, 7), (1, 2, 6, 5), (3, 7, 8, 4), (1, 5, 7, 3), (2, 4, 8, 6)]
    obj = tmp_path / "box.obj"
    obj.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in verts) +
                   "".join("f " + " ".join(map(str, f)) + "\n" for f in faces))
    body = Body("mesh", (Shape(Mesh(str(obj))),), Pose([0.5, 0.0, 0.1]), mass=0.1)
    adapter.load_scene(Scene(bodies=(TABLE, body)))
    adapter.reset_robot(Pose([0.3, -0.2, 0.4], GRASP_DOWN), GRIPPER_MAX)
    adapter.hold(20)
    assert adapter.state().bodies["mesh"].pose.p[2] == pytest.approx(h, abs=3e-3)


def test_timed_counts_the_steps_and_the_engine_time_inside_them(adapter):
    grasp_block(adapter)
    with adapter.timed() as clock:
        for a in _lift_actions(3):
            adapter.step(a)
    assert clock.steps == 3
    assert 0.0 < clock.engine_seconds < clock.step_seconds
    adapter.step(_lift_actions(1)[0])  # outside the block nothing is counted
    assert clock.steps == 3 and adapter.clock is None
