"""insert_tube: insert a held test tube into a tight hole in a surface inclined 30 degrees.

Description:
    A block whose top face is inclined 30 deg has a square hole of 2.05 cm side. The
    pre-phase closes the gripper on a 2.0 cm test tube (rounded bottom) and brings its tip
    2.5 cm above the hole along the hole's axis, with a small lateral approach offset. The
    policy must centre the tube on the hole and advance it along the axis.
Randomisations:
    slot x +-5 mm, y +-10 mm; approach offset 1-4 mm in the hole's x and y, random signs.
Success conditions:
    tube tip more than 3 cm past the hole's entrance, lateral error under 5 mm (absolute
    value; UniVTAC's code forgot it), tilt to the hole axis under 15 deg, in-hand slip under
    3 cm. Unsafe: slip > 3 cm, tube dropped, press > 8 mm.

Deviations from UniVTAC, for a rigid-body port: the hole is square (a 2.05 cm square
around a 2.0 cm round tube; primitives only, the same in all three engines) with a 1.5 mm
chamfer; the tube is flat-bottomed, because a rigid hemispherical bottom funnels any offset
under ~9 mm into the hole and makes the approach offset meaningless (measured: 87% of
straight pushes went in with 4 mm of aim error); the tube is grasped in the pre-phase by
closing on it in place rather than by a pick from a rack.
What touch reveals here: edge contact. A tube that lands on the hole's rim is pushed back
along the pads (shear) and tilted in the grasp (twist), on the side of the offset.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from adapters.base import SimAdapter
from harness.geometry import Pose
from harness.policies import ScriptedPolicy, approach_gripper
from harness.scene import Body, Box, Cylinder, Scene, Shape
from harness.tasks.base import TABLE, Episode, Task, move_towards
from harness.types import Observation

TUBE_RADIUS = 0.010
TUBE_LENGTH = 0.10  # overall, caps included
TUBE_MASS = 0.03
TUBE_FRICTION = 0.5
HOLE_HALF = 0.01025  # 2.05 cm square
CHAMFER = 0.0015  # 45-degree lead-in: the capture range for a flat-bottomed tube
BLOCK_HALF = 0.05
BLOCK_DEPTH = 0.05
INCLINE = np.deg2rad(30.0)
GRASP_FROM_TOP = 0.025  # grasp point below the tube's top end
TIP_IN_EE = TUBE_LENGTH - GRASP_FROM_TOP  # tip along the grasp frame's z
APPROACH_HEIGHT = 0.025  # tip above the entrance at the hand-over
TARGET_DEPTH = 0.045
PRE_GRIP_FORCE = 15.0  # N per pad during the pre-phase grasp
GRIP_STIFFNESS = 2000.0  # adapters.base.GripperModel


def hole_frame(params: dict) -> Pose:
    """Origin at the centre of the hole's entrance, z out of the hole (tilted 30 deg)."""
    return Pose([0.55 + params["slot_x"], params["slot_y"], 0.12],
                Rotation.from_euler("y", INCLINE).as_quat())


def block_shapes() -> tuple[Shape, ...]:
    """Walls around a square hole with a 45-degree chamfer at its entrance, in the hole
    frame (top face at z = 0). Each side is one wall below the chamfer, one beside it and
    one slab whose face is the chamfer; the four sides are the +x side turned about z."""
    w, h, d, c, t = BLOCK_HALF, HOLE_HALF, BLOCK_DEPTH, CHAMFER, 0.002
    colour = (0.3, 0.35, 0.45, 1.0)
    s2 = np.sqrt(2.0)
    side = [
        (Box(((w - h) / 2, w, (d - c) / 2)), Pose([(h + w) / 2, 0.0, -(d + c) / 2])),
        (Box(((w - h - c) / 2, w, c / 2)), Pose([(h + c + w) / 2, 0.0, -c / 2])),
        (Box((c / s2, w, t)), Pose.from_euler([h + c / 2 + t / s2, 0.0, -c / 2 - t / s2],
                                              [0.0, -np.pi / 4, 0.0])),
    ]
    shapes = []
    for k in range(4):
        turn = Pose.from_euler([0, 0, 0], [0.0, 0.0, k * np.pi / 2])
        shapes += [Shape(box, turn * pose, colour) for box, pose in side]
    return tuple(shapes)


def ee_for_tip(hole: Pose, tip_in_hole: np.ndarray) -> Pose:
    """Grasp pose that puts the (nominally held) tube tip at a point given in the hole
    frame, with the tube along the hole's axis."""
    q = (hole.rotation * Rotation.from_euler("x", np.pi)).as_quat()
    tip_world = hole.apply(tip_in_hole)
    return Pose(tip_world - TIP_IN_EE * Pose(q=q).axis(2), q)


class InsertTubeScript(ScriptedPolicy):
    """Centre over the (believed) hole, then advance along its axis.

    privileged (expert): the true hole and the true tube in the hand, every step; backs off
    and re-centres if the tube stops advancing (contact-aware).
    reference: the hole from a biased, noisy estimate and the tube assumed rigidly where it
    was grasped; fixed speed, no reaction to contact (contact-blind).
    """

    def __init__(self, task: "InsertTube", ep: Episode, sim: SimAdapter | None, hole: Pose,
                 speed: float, chunk_size: int = 8) -> None:
        super().__init__(chunk_size)
        self.task, self.ep, self.sim, self.hole, self.speed = task, ep, sim, hole, speed
        self.grip = ep.data["grip"]
        self.tip_in_ee = np.array([0.0, 0.0, TIP_IN_EE])  # reference: as grasped, nominally
        self.best_depth, self.stalled, self.backing_off = -1.0, 0, False

    def update(self, obs: Observation) -> None:
        if self.sim is None:
            return
        # privileged: the tube's real tip in the hand, and whether it is still advancing
        self.tip_in_ee = obs.robot.ee_pose.inv().apply(self.task.tip(self.sim))
        depth = -self.hole.inv().apply(self.task.tip(self.sim))[2]
        self.stalled = self.stalled + 1 if depth < self.best_depth + 5e-4 else 0
        self.best_depth = max(self.best_depth, depth)
        if self.stalled > 3 and depth < 0.005:  # jammed on the rim: back off, re-centre
            self.backing_off, self.stalled = True, -6
        elif self.stalled == 0:
            self.backing_off = False

    def rule(self, ee: Pose, gripper_command: float) -> np.ndarray:
        if gripper_command > self.grip + 1e-4:
            return np.array([0, 0, 0, 0, 0, 0, approach_gripper(gripper_command, self.grip)])
        tip = self.hole.inv().apply(ee.apply(self.tip_in_ee))
        lateral = np.linalg.norm(tip[:2])
        depth = -tip[2]
        goal = np.array([0.0, 0.0, min(tip[2], APPROACH_HEIGHT)])
        if lateral < 5e-4 or depth > 0.002:
            goal = np.array([0.0, 0.0, max(-TARGET_DEPTH, tip[2] - self.speed)])
        if self.backing_off:
            goal = np.array([0.0, 0.0, APPROACH_HEIGHT])
        # Shift the grasp frame by the same displacement as the tip needs.
        target_ee = ee_for_tip(self.hole, goal)
        correction = self.hole.apply(goal) - self.hole.apply(tip)
        target = Pose(ee.p + correction, target_ee.q)
        d = move_towards(ee, target, max(self.speed, 0.004), 0.1)
        return np.concatenate([d, [self.grip]])


class InsertTube(Task):
    name = "insert_tube"
    instruction = "insert the test tube into the hole"
    horizon = 80
    held_object = "tube"
    slip_limit = 0.03

    def sample(self, rng: np.random.Generator) -> dict:
        signs = rng.choice([-1.0, 1.0], size=2)
        offset = signs * rng.uniform(0.001, 0.004, size=2)
        return {"slot_x": float(rng.uniform(-0.005, 0.005)),
                "slot_y": float(rng.uniform(-0.01, 0.01)),
                "offset_x": float(offset[0]), "offset_y": float(offset[1])}

    def scene(self, params: dict) -> Scene:
        hole = hole_frame(params)
        block = Body("block", block_shapes(), hole)
        start = self.handover_ee(params)
        tube_pose = start * Pose([0.0, 0.0, TUBE_LENGTH / 2.0 - GRASP_FROM_TOP])
        tube = Body("tube", (Shape(Cylinder(TUBE_RADIUS, TUBE_LENGTH),
                                   rgba=(0.85, 0.9, 0.95, 1.0)),), tube_pose,
                    mass=TUBE_MASS, friction=TUBE_FRICTION)
        return Scene(bodies=(TABLE, block, tube))

    def handover_ee(self, params: dict) -> Pose:
        tip = np.array([params["offset_x"], params["offset_y"], APPROACH_HEIGHT])
        return ee_for_tip(hole_frame(params), tip)

    def pre_phase(self, sim: SimAdapter, ep: Episode) -> None:
        # The tube starts between the open fingers (the body is placed there by the scene);
        # closing on it is the grasp. Gravity is off for nothing: the tube simply falls a
        # little until the pads catch it, as it would from a rack.
        grip = TUBE_RADIUS - PRE_GRIP_FORCE / GRIP_STIFFNESS
        ep.data["grip"] = grip
        sim.reset_robot(self.handover_ee(ep.params), TUBE_RADIUS + 0.004)
        sim.set_body_pose("tube", self.handover_ee(ep.params) *
                          Pose([0.0, 0.0, TUBE_LENGTH / 2.0 - GRASP_FROM_TOP]))
        for _ in range(3):
            sim.step([0, 0, 0, 0, 0, 0, grip])
        sim.hold(3)

    # -------------------------------------------------------------- judging
    def tip(self, sim: SimAdapter) -> np.ndarray:
        pose = sim.state().bodies["tube"].pose
        return pose.apply([0.0, 0.0, TUBE_LENGTH / 2.0])

    def _in_hole(self, sim: SimAdapter, ep: Episode) -> tuple[float, float, float]:
        hole = hole_frame(ep.params)
        pose = sim.state().bodies["tube"].pose
        tip = hole.inv().apply(self.tip(sim))
        axis = hole.inv().rotate(pose.axis(2))
        tilt = float(np.arccos(np.clip(-axis[2], -1.0, 1.0)))
        # lateral error of the tube axis where it crosses the entrance plane
        entrance = hole.inv().apply(pose.p)
        if abs(axis[2]) > 1e-6:
            entrance = entrance - axis * (entrance[2] / axis[2])
        return float(-tip[2]), float(np.linalg.norm(entrance[:2])), tilt

    def success(self, sim: SimAdapter, ep: Episode) -> bool:
        depth, lateral, tilt = self._in_hole(sim, ep)
        return bool(depth > 0.03 and lateral < 0.005 and tilt < np.deg2rad(15.0)
                    and self.slip(sim, ep) < self.slip_limit)

    def early_stop(self, sim: SimAdapter, ep: Episode) -> str | None:
        reason = super().early_stop(sim, ep)
        if reason:
            return reason
        touching = any(c.body == "tube" for pad in ("left", "right") for c in sim.contacts(pad))
        if not touching:
            return "dropped"
        return None

    def progress(self, sim: SimAdapter, ep: Episode) -> float:
        depth, lateral, tilt = self._in_hole(sim, ep)
        align = 1.0 - np.clip(lateral / 0.005, 0.0, 1.0)
        advance = np.clip((depth + APPROACH_HEIGHT) / (0.03 + APPROACH_HEIGHT), 0.0, 1.0)
        return float(0.3 * align + 0.7 * advance * (tilt < np.deg2rad(15.0)))

    # -------------------------------------------------------------- policies
    def expert(self, sim: SimAdapter, ep: Episode) -> ScriptedPolicy:
        return InsertTubeScript(self, ep, sim, hole_frame(ep.params), speed=0.004)

    def reference(self, sim: SimAdapter, ep: Episode, rng: np.random.Generator) -> ScriptedPolicy:
        true = hole_frame(ep.params)
        bias = rng.normal(0.0, 0.0025, size=2)  # a camera's hole estimate, per episode
        believed = true * Pose([bias[0], bias[1], 0.0])
        return InsertTubeScript(self, ep, None, believed, speed=0.006)
