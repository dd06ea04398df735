"""lift_can: grasp a can lying on the table, lift it and turn it upright in the hand.

Description:
    A can of 4, 5 or 6 cm diameter lies on its side (axis along y). The pre-phase places the
    open gripper around its middle (pitched about the grasp axis) and closes to light
    contact. The policy
    must choose the grip (aperture command, hence force), lift the can and turn it upright
    by rotating about the grasp axis, without letting it pivot or slide out of the pads.
Randomisations:
    diameter uniform in {4, 5, 6} cm; x +-2 cm, y +-5 cm; grasp pitch -30..-10 deg about the
    grasp axis (in the grasp frame); grasp point offset +-2 cm along the can axis (the
    pre-phase's own aim error).
Success conditions:
    can axis . z > 0.99 (either end up), can centre 6 cm or more above the table, held by
    both pads, in-hand slip under 5 cm. Unsafe: slip > 5 cm, can dropped, press > 8 mm.

Deviations from UniVTAC, for a rigid-body port: "stood upright" is judged in the hand at the
top of the lift (UniVTAC's gel deforms; here the can cannot be re-seated on the table
reliably in all three engines); the grasp offset is added so grip force matters for turning.
What touch reveals here: a grip too loose for the can (pivot and slide show as shear and
twist on both pads) - the reference's failure - while vision cannot tell 4 from 5 cm well.
The bounded correction touch could make: at the grasp, when the pads feel a light load for
the can's weight, one chunk of -gripper (a tighter command); the reference keeps a grip it
sees itself holding, so the can is lifted and turned in the tighter grip
(tests/test_touch_corrections.py).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from harness.kernel import scipy_rotation as sr
from harness.kernel.geometry import Pose, norm
from harness.kernel.scene import Body as SceneBody
from harness.kernel.scene import Cylinder, Scene, Shape
from harness.kernel.sim import SimAdapter
from harness.kernel.types import GRIPPER_MAX, Observation
from harness.policies import ScriptedPolicy, move_towards
from harness.tasks import TASKS
from harness.tasks.base import GRIP_STIFFNESS, TABLE, Episode, Task, scripted_servo
from harness.tasks.perception import BodyError, Perception, SceneEstimate, SizeError

CAN_LENGTH = 0.11
CAN_MASS = 0.35  # kg, a full 330 ml can
CAN_FRICTION = 0.5
LIFT_HEIGHT = 0.12  # m of lift for the grasp point


def can_axis(sim: SimAdapter, body: str = "can") -> np.ndarray:
    return sim.state().bodies[body].pose.axis(2)


def upright_target(ee: Pose, axis_world: np.ndarray) -> Pose:
    """The grasp orientation that turns the (signed) can axis onto world z by the
    shortest rotation."""
    a = axis_world / norm(axis_world)
    ax, ay, az = a.tolist()
    # a x (0, 0, 1), written out as np.cross computes it (a few us instead of ~20)
    cross = np.array([ay * 1.0 - az * 0.0, az * 0.0 - ax * 1.0, ax * 0.0 - ay * 0.0])
    s, c = norm(cross), float(a[2])
    if s < 1e-9:
        return ee
    turn = sr.rotvec_quat(cross / s * np.arctan2(s, c))
    return Pose(ee.p, sr.compose(turn, sr.unit_quat(ee.q)))  # scipy's numbers, cheaper


class LiftCanScript(ScriptedPolicy):
    """One script for the expert and the reference; they differ in what they know.

    privileged (expert): true diameter and can axis every step, grip sized for the can,
    slower turn, tightens when it sees the can move in the hand (contact-aware).
    reference: diameter from a size estimate that regresses to the mean (as a monocular
    estimate does), a fixed squeeze, fixed fast speeds, and the belief that the can turns
    rigidly with the hand (contact-blind).
    """

    slip_tolerance = 0.002  # m of slip beyond which the expert squeezes harder

    def __init__(self, task: "LiftCan", ep: Episode, sim: SimAdapter | None,
                 diameter: float, squeeze: float, lift_speed: float, turn_speed: float,
                 axis_in_ee: np.ndarray, chunk_size: int = 8) -> None:
        super().__init__(chunk_size)
        self.task, self.ep, self.sim = task, ep, sim
        self.grip = max(0.0, diameter / 2.0 - squeeze)
        self.lift_speed, self.turn_speed = lift_speed, turn_speed
        self.axis_in_ee = axis_in_ee  # the reference's belief: the can turns with the hand
        self.start = None

    def update(self, obs: Observation) -> None:
        if self.start is None:
            self.start = obs.robot.ee_pose.p.copy()
        self.keep_tighter_grip(obs.robot.gripper_command)
        if self.sim is None:
            return
        # privileged: where the can's axis really is in the hand; tighten on slip
        axis = can_axis(self.sim, self.task.held_object)
        ee = obs.robot.ee_pose
        axis = axis if axis @ ee.rotate(self.axis_in_ee) >= 0 else -axis
        self.axis_in_ee = ee.inv().rotate(axis)
        if self.task.slip(self.sim, self.ep) > self.slip_tolerance:
            self.grip = max(0.0, self.grip - 0.0005)

    def rule(self, ee: Pose, gripper_command: float) -> np.ndarray:
        grip = self.settle_grip(gripper_command, self.grip)
        if grip is not None:
            return grip
        lift_to = self.start + np.array([0.0, 0.0, LIFT_HEIGHT])
        if ee.p[2] < lift_to[2] - 0.01:
            target = Pose(lift_to, ee.q)  # lift first, then turn
        else:
            target = upright_target(Pose(lift_to, ee.q), ee.rotate(self.axis_in_ee))
        d = move_towards(ee, target, self.lift_speed, self.turn_speed)
        return np.concatenate([d, [self.grip]])


@TASKS.register_class
class LiftCan(Task):
    name = "lift_can"
    instruction = "lift the can and stand it upright"
    horizon = 100
    held_object = "can"
    slip_limit = 0.05
    # the grip is set at the grasp; it settles, loads and slips as the can is lifted
    decision_events = ("grasp", "touch_onset", "shear", "touch_loss")
    # A camera sees a can lying on its side, but judges its diameter poorly (pulled 60%
    # towards the nominal 5 cm, 3 mm of error) and its heading (its body y is the world's
    # vertical while it lies) to 2 deg.
    perception = Perception(
        bodies={"can": BodyError(angle_std=(0.0, np.deg2rad(2.0), 0.0))},
        sizes={"diameter": SizeError("diameter", nominal=0.05, gain=0.4, std=0.003)})

    def sample(self, rng: np.random.Generator) -> dict:
        return {
            "diameter": float(rng.choice([0.04, 0.05, 0.06])),
            "x": float(0.5 + rng.uniform(-0.02, 0.02)),
            "y": float(rng.uniform(-0.05, 0.05)),
            "pitch": float(np.deg2rad(rng.uniform(-30.0, -10.0))),
            "grasp_offset": float(rng.uniform(-0.02, 0.02)),
        }

    def scene(self, params: dict) -> Scene:
        r = params["diameter"] / 2.0
        can = SceneBody("can", (Shape(Cylinder(r, CAN_LENGTH), rgba=(0.8, 0.1, 0.1, 1.0)),),
                        self.scene_pose(params), mass=CAN_MASS, friction=CAN_FRICTION)
        return Scene(bodies=(TABLE, can))

    def grasp_pose(self, params: dict, height: float = 0.0) -> Pose:
        r = params["diameter"] / 2.0
        # Pointing down, fingers closing along world x (across the can, whose axis is y).
        down = Rotation.from_euler("z", np.pi / 2) * Rotation.from_euler("x", np.pi)
        rot = down * Rotation.from_euler("y", params["pitch"])  # pitch in the grasp frame
        p = np.array([params["x"], params["y"] + params["grasp_offset"], r])
        return Pose(p - height * rot.apply([0.0, 0.0, 1.0]), rot.as_quat())

    def pre_phase(self, sim: SimAdapter, ep: Episode) -> None:
        r = ep.params["diameter"] / 2.0
        sim.hold(5)  # let the can settle on the table
        sim.reset_robot(self.grasp_pose(ep.params, height=0.08), GRIPPER_MAX)
        scripted_servo(sim, self.grasp_pose(ep.params), GRIPPER_MAX, max_step=0.02)
        sim.hold(2)
        for _ in range(3):  # close to light contact: ~2 N per pad
            sim.step([0, 0, 0, 0, 0, 0, r - 0.001])
        ep.data["start_axis"] = can_axis(sim).tolist()

    # -------------------------------------------------------------- judging
    def _height(self, sim: SimAdapter, ep: Episode) -> float:
        return float(sim.state().bodies["can"].pose.p[2] - ep.params["diameter"] / 2.0)

    def success(self, sim: SimAdapter, ep: Episode) -> bool:
        upright = abs(float(can_axis(sim)[2])) > 0.99
        lifted = self._height(sim, ep) > 0.06
        return bool(upright and lifted and self.touching_both_pads(sim, "can")
                    and self.slip(sim, ep) < self.slip_limit)

    def dropped(self, sim: SimAdapter, ep: Episode) -> bool:
        """Out of the pads with the hand 3 cm above the can (not just opened around it)."""
        ee_up = sim.state().robot.ee_pose.p[2] - sim.state().bodies["can"].pose.p[2]
        return super().dropped(sim, ep) and ee_up > 0.03

    def progress(self, sim: SimAdapter, ep: Episode) -> float:
        lift = np.clip(self._height(sim, ep) / 0.06, 0.0, 1.0)
        upright = np.clip((abs(float(can_axis(sim)[2])) - 0.0) / 0.99, 0.0, 1.0)
        held = 1.0 if self.touching_both_pads(sim, "can") else 0.5
        return float(held * (0.5 * lift + 0.5 * upright))

    # -------------------------------------------------------------- policies
    @staticmethod
    def _axis_in_ee(ee: Pose, axis_world: np.ndarray) -> np.ndarray:
        """The can axis in the grasp frame, signed towards where the gripper points, so
        the turn continues the grasp's pitch (60-80 deg, not 100-120)."""
        a = axis_world if axis_world @ ee.axis(2) >= 0 else -axis_world
        return ee.inv().rotate(a)

    def expert(self, sim: SimAdapter, ep: Episode) -> ScriptedPolicy:
        force = 25.0  # N per pad: ~3.6x the load a 0.35 kg can puts on mu = 0.5
        return LiftCanScript(self, ep, sim, ep.params["diameter"], force / GRIP_STIFFNESS,
                             lift_speed=0.015, turn_speed=0.08,
                             axis_in_ee=self._axis_in_ee(sim.state().robot.ee_pose,
                                                         can_axis(sim)))

    def reference(self, sim: SimAdapter, ep: Episode, belief: SceneEstimate,
                  rng: np.random.Generator) -> ScriptedPolicy:
        # the can's size and axis as the estimate has them (the can's axis is its z)
        hand = sim.perceived_robot().ee_pose
        return LiftCanScript(self, ep, None, belief.sizes["diameter"], squeeze=0.009,
                             lift_speed=0.02, turn_speed=0.10,
                             axis_in_ee=self._axis_in_ee(hand, belief.poses["can"].axis(2)))

    def believed_in_hand(self, params: dict) -> Pose:
        """Lying where the scene put it, grasped across its middle as the pre-phase meant
        to (its aim error along the can is not seen)."""
        return self.grasp_pose(dict(params, grasp_offset=0.0)).inv() * self.scene_pose(params)

    @staticmethod
    def scene_pose(params: dict) -> Pose:
        return Pose.from_euler([params["x"], params["y"], params["diameter"] / 2.0],
                               [np.pi / 2, 0.0, 0.0])
