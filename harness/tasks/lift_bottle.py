"""lift_bottle: pick up a bottle lying on the table, turn it upright in the hand and stand it
on the spot beside the wall.

Description:
    A bottle (6 cm body, 2.4 cm neck, 17 cm long) lies on its side, neck towards a 14 cm
    step whose back is a wall (flush with the step's top). The pre-phase places the open
    gripper around the body (pitched about the grasp axis) and closes to light contact. The
    policy must choose the grip, lift the bottle, turn it neck-up by rotating about the
    grasp axis without letting it pivot in the pads, carry it to the spot on the step, 3 mm
    from the wall's face, set it down and let go.
Randomisations:
    bottle x +-1 cm, y +-5 cm, yaw +-10 deg; grasp pitch -15..0 deg; grasp point +-1 cm
    along the body (the pre-phase's aim error); mass 0.15-0.45 kg (its fill, which the
    image does not show).
Success conditions:
    the bottle standing on its base (axis . z > 0.99), base within 2 cm of the wall spot,
    released and still. Unsafe: slip > 5 cm (while held), dropped away from the spot,
    press > 8 mm.

Deviations from UniVTAC, for a rigid-body port: the bottle is turned upright in the hand and
set down on a 14 cm step by the wall (the spot is 3 mm from its face) rather than pivoted up
against the wall, which rigid contacts do not reproduce alike in three engines. The step
keeps the hand, horizontal after the turn, off the table: with the base on the table the
Panda's forearm (PyBullet) or wrist link (PhysX) meets it; at 6 and 10 cm PhysX still did.
The wall ends flush with the step's top (the fingers point at it after the turn; a taller
wall was not measured). The bottle is two cylinders.
What touch reveals here: a grip too loose for the turn - the bottle pivots about the pads'
normal (twist on both gels) and is set down tilted - the reference's failure.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from harness.kernel.geometry import Pose, norm
from harness.kernel.scene import Body, Box, Cylinder, Scene, Shape
from harness.kernel.sim import SimAdapter
from harness.kernel.types import GRIPPER_MAX, Observation
from harness.policies import ScriptedPolicy, SpotRelease, move_towards
from harness.tasks import TASKS
from harness.tasks.base import GRIP_STIFFNESS, TABLE, Episode, SetDownTask, scripted_servo
from harness.tasks.lift_can import LiftCanScript, upright_target
from harness.tasks.perception import Perception, SceneEstimate

RADIUS, BODY_LEN, NECK_R, NECK_LEN = 0.03, 0.12, 0.012, 0.05
LENGTH = BODY_LEN + NECK_LEN
FRICTION = 0.5
LEDGE = 0.14  # height of the ledge at the wall's foot the bottle stands on
SPOT = np.array([0.5, -0.12, LEDGE])  # where the base should stand
WALL_Y = SPOT[1] - RADIUS - 0.003  # the wall's face, beyond the spot
START = (0.5, 0.07)  # where the bottle lies, neck pointing at the wall (-y)
# The base this close to the spot counts as set down on it: a long bottle hangs less
# steadily than a placed prism, hence 1 mm more than the placing tasks'.
RELEASE_TOLERANCE = 0.005


def bottle_shapes() -> tuple[Shape, ...]:
    """Body and neck along the body frame's z (base at -LENGTH/2, neck end at +LENGTH/2)."""
    glass = (0.3, 0.6, 0.35, 1.0)
    return (Shape(Cylinder(RADIUS, BODY_LEN), Pose([0, 0, -LENGTH / 2 + BODY_LEN / 2]), glass),
            Shape(Cylinder(NECK_R, NECK_LEN), Pose([0, 0, LENGTH / 2 - NECK_LEN / 2]), glass))


class LiftBottleScript(LiftCanScript):
    """The lift-and-turn of lift_can, then carry the base over the spot, set it down, let
    go and back off. The belief about where the base is in the hand is privileged for the
    expert; the reference believes the bottle turned rigidly with the hand."""

    slip_tolerance = 0.006  # the turn itself shifts a long bottle a few mm in the pads

    def __init__(self, task: "LiftBottle", ep: Episode, sim: SimAdapter | None,
                 base_in_ee: np.ndarray, **kw) -> None:
        super().__init__(task, ep, sim, **kw)
        self.base_in_ee = base_in_ee
        self.release = SpotRelease(SPOT, RELEASE_TOLERANCE, 0.01)

    def _releasing(self, ee: Pose, gripper_command: float) -> bool:
        return self.release.releasing(ee.apply(self.base_in_ee), gripper_command, self.grip)

    def update(self, obs: Observation) -> None:
        ee = obs.robot.ee_pose
        if self.release.note(ee.apply(self.base_in_ee), obs.robot.gripper_command, self.grip):
            return
        super().update(obs)
        if self.sim is not None:
            self.base_in_ee = obs.robot.ee_pose.inv().apply(self.task.base_point(self.sim))

    def rule(self, ee: Pose, gripper_command: float) -> np.ndarray:
        if self._releasing(ee, gripper_command):
            return self.release.action(ee, gripper_command)
        axis = ee.rotate(self.axis_in_ee)
        if gripper_command > self.grip + 1e-4 or axis[2] < 0.999:
            return super().rule(ee, gripper_command)  # grip, lift, turn upright
        base = ee.apply(self.base_in_ee)
        off = norm(base[:2] - SPOT[:2])
        if off > 0.01:
            goal = np.array([SPOT[0], SPOT[1], max(base[2], SPOT[2] + 0.03)])
        elif off > 0.003:
            goal = SPOT + [0, 0, 0.01]
        else:
            goal = SPOT + [0, 0, 0.0015]
            if base[2] - SPOT[2] < 0.003:  # standing: let go
                return self.release.let_go(gripper_command)
        upright = upright_target(ee, axis)
        target = Pose(ee.p + (goal - base), upright.q)
        d = move_towards(ee, target, self.lift_speed, self.turn_speed)
        return np.concatenate([d, [self.grip]])


@TASKS.register_class
class LiftBottle(SetDownTask):
    name = "lift_bottle"
    instruction = "stand the bottle up next to the wall"
    horizon = 140
    held_object = "bottle"
    slip_limit = 0.05
    # the grip is set at the grasp; it settles and loads as the bottle is lifted and turned
    decision_events = ("grasp", "touch_onset", "shear")
    perception = Perception(unseen=("mass",))  # the fill (0.15-0.45 kg) is not in the image

    def sample(self, rng: np.random.Generator) -> dict:
        return {"x": float(START[0] + rng.uniform(-0.01, 0.01)),
                "y": float(START[1] + rng.uniform(-0.05, 0.05)),
                "yaw": float(np.deg2rad(rng.uniform(-10.0, 10.0))),
                "pitch": float(np.deg2rad(rng.uniform(-15.0, 0.0))),
                "grasp_offset": float(rng.uniform(-0.01, 0.01)),
                "mass": float(rng.uniform(0.15, 0.45))}

    def _lying(self, params: dict) -> Pose:
        # axis (base -> neck) along -y turned by yaw; turned neck-up about the pads' closing
        # axis (x) it leaves the fingers pointing at the wall
        rot = Rotation.from_euler("z", params["yaw"]) * Rotation.from_euler("x", np.pi / 2)
        return Pose([params["x"], params["y"], RADIUS], rot.as_quat())

    def scene(self, params: dict) -> Scene:
        bottle = Body("bottle", bottle_shapes(), self._lying(params), mass=params["mass"],
                      friction=FRICTION)
        grey = (0.6, 0.6, 0.65, 1.0)
        # the wall (0.14 m) ends flush with the step's top: the fingers point at it after
        # the turn, and a taller wall was not measured
        wall = Body("wall", (Shape(Box((0.08, 0.01, 0.07)), Pose([0, -0.01, 0.07]), grey),
                             Shape(Box((0.08, 0.03, LEDGE / 2)), Pose([0, 0.03, LEDGE / 2]),
                                   (0.5, 0.5, 0.55, 1.0))),
                    Pose([SPOT[0], WALL_Y, 0.0]))
        return Scene(bodies=(TABLE, bottle, wall))

    def grasp_pose(self, params: dict, height: float = 0.0) -> Pose:
        lying = self._lying(params)
        z_grasp = -LENGTH / 2 + BODY_LEN / 2 + params["grasp_offset"]
        p = lying.apply([0.0, 0.0, z_grasp])
        down = (Rotation.from_euler("z", params["yaw"]) * Rotation.from_euler("z", np.pi / 2)
                * Rotation.from_euler("x", np.pi))
        rot = down * Rotation.from_euler("y", params["pitch"])
        return Pose(p - height * rot.apply([0.0, 0.0, 1.0]), rot.as_quat())

    def pre_phase(self, sim: SimAdapter, ep: Episode) -> None:
        sim.hold(5)
        sim.reset_robot(self.grasp_pose(ep.params, height=0.08), GRIPPER_MAX)
        scripted_servo(sim, self.grasp_pose(ep.params), GRIPPER_MAX, max_step=0.02)
        sim.hold(2)
        for _ in range(3):  # close to light contact
            sim.step([0, 0, 0, 0, 0, 0, RADIUS - 0.001])
        # how far the base has to go, from the hand-over on: progress is measured from here
        ep.data["start_dist"] = float(np.linalg.norm(self.base_point(sim)[:2] - SPOT[:2]))

    # -------------------------------------------------------------- judging
    def base_point(self, sim: SimAdapter) -> np.ndarray:
        return sim.state().bodies["bottle"].pose.apply([0.0, 0.0, -LENGTH / 2])

    def axis(self, sim: SimAdapter) -> np.ndarray:
        return sim.state().bodies["bottle"].pose.axis(2)

    def held(self, sim: SimAdapter) -> bool:
        return self.touching_a_pad(sim, "bottle")

    def success(self, sim: SimAdapter, ep: Episode) -> bool:
        base = self.base_point(sim)
        still = np.linalg.norm(sim.state().bodies["bottle"].linear_velocity) < 0.02
        return bool(self.axis(sim)[2] > 0.99 and np.linalg.norm(base[:2] - SPOT[:2]) < 0.02
                    and base[2] - SPOT[2] < 0.01 and still and not self.held(sim))

    def landed_on_spot(self, sim: SimAdapter, ep: Episode) -> bool:
        base = self.base_point(sim)
        return bool(np.linalg.norm(base[:2] - SPOT[:2]) < 0.05 and base[2] - SPOT[2] < 0.03)

    def after_release(self, sim: SimAdapter, ep: Episode) -> str | None:
        return "toppled" if self.axis(sim)[2] < 0.7 else None  # it stands, or it toppled

    def progress(self, sim: SimAdapter, ep: Episode) -> float:
        base = self.base_point(sim)
        closer = 1.0 - np.clip(np.linalg.norm(base[:2] - SPOT[:2])
                               / max(ep.data["start_dist"], 1e-6), 0, 1)
        upright = np.clip(self.axis(sim)[2], 0.0, 1.0)
        return float(np.clip(0.5 * upright + 0.5 * closer * upright, 0.0, 0.999))

    # -------------------------------------------------------------- policies
    def _neck_in_ee(self, ee: Pose, axis_world: np.ndarray) -> np.ndarray:
        return ee.inv().rotate(axis_world)

    def expert(self, sim: SimAdapter, ep: Episode) -> ScriptedPolicy:
        ee = sim.state().robot.ee_pose
        force = 30.0  # N per pad
        return LiftBottleScript(self, ep, sim, ee.inv().apply(self.base_point(sim)),
                                diameter=2 * RADIUS, squeeze=force / GRIP_STIFFNESS,
                                lift_speed=0.015, turn_speed=0.08,
                                axis_in_ee=self._neck_in_ee(ee, self.axis(sim)))

    def reference(self, sim: SimAdapter, ep: Episode, belief: SceneEstimate,
                  rng: np.random.Generator) -> ScriptedPolicy:
        # believed: the bottle where the estimate puts it in the hand (grasped where the
        # pre-phase aimed), turning rigidly with the hand; a fixed squeeze sized for a
        # nominal bottle
        bottle_in_ee = sim.perceived_robot().ee_pose.inv() * belief.poses["bottle"]
        return LiftBottleScript(self, ep, None, bottle_in_ee.apply([0.0, 0.0, -LENGTH / 2]),
                                diameter=2 * RADIUS, squeeze=self.reference_squeeze,
                                lift_speed=0.02, turn_speed=self.reference_turn_speed,
                                axis_in_ee=bottle_in_ee.axis(2))

    def believed_in_hand(self, params: dict) -> Pose:
        """Lying where the image shows it, grasped where the pre-phase aimed (its aim
        error along the bottle is not seen)."""
        return self.grasp_pose(dict(params, grasp_offset=0.0)).inv() * self._lying(params)

    reference_squeeze = 0.012  # m of squeeze: 24 N per pad
    reference_turn_speed = 0.15  # rad per step: it believes the bottle turns rigidly
