"""Peg-in-hole insertion, written once for every insertion task (insert_tube, insert_HDMI,
insert_hole): a held peg, a fixed block with a chamfered rectangular hole, and one script
that centres the peg's tip on the (believed) hole, aligns the peg's axis with the hole's and
advances along it.

The tasks differ only in an `InsertionSpec` (peg and hole sizes, incline, tolerances) and in
their randomisation (`sample`): a config, not a copied file. Frames:

- hole frame: origin at the centre of the hole's entrance, z out of the hole;
- peg frame: origin at the peg's tip (the end that goes in), z from the tip towards the top,
  so a seated peg's frame is the hole frame moved down its axis;
- the grasp (ee) frame: z along the fingers, pads closing along y.

A peg held straight has peg-in-ee = Rx(pi) about the tip offset; a peg tilted in the hand
(insert_HDMI's grasp pitch) adds a rotation about the pads' closing axis, which only touch
or privilege can tell.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.spatial.transform import Rotation

from harness.kernel.geometry import (
    Pose,
    apply_delta_rotation,
    norm,
    rotation_delta,
    rotation_distance,
)
from harness.kernel.scene import Body, Box, Cylinder, Scene, Shape
from harness.kernel.sim import SimAdapter
from harness.kernel.types import Observation
from harness.policies import ScriptedPolicy
from harness.tasks.base import GRIP_STIFFNESS, TABLE, Episode, Task
from harness.tasks.perception import BodyError, Perception, SceneEstimate

MAX_TURN = 0.05  # rad per action of the scripts: a faster turn flings a long peg in the pads


@dataclass(frozen=True)
class InsertionSpec:
    peg_length: float  # m, tip to top
    peg_half_width: tuple[float, float]  # half extents across the axis (x, y of the peg)
    round_peg: bool  # a cylinder of radius peg_half_width[0], else a box
    hole_half: tuple[float, float]  # half extents of the hole (x, y of the hole frame)
    chamfer: float  # 45-degree lead-in at the entrance
    grasp_from_top: float  # grasp point below the peg's top end
    approach_height: float  # tip above the entrance at the hand-over (along the hole axis)
    target_depth: float  # how far the script pushes
    success_depth: float  # tip past the entrance for success
    lateral_tol: float = 0.005
    tilt_tol: float = np.deg2rad(15.0)
    grip_force: float = 15.0  # N per pad in the pre-phase grasp
    peg_mass: float = 0.03
    peg_friction: float = 0.5
    block_half: float = 0.05
    block_depth: float = 0.05
    hole_centre: tuple[float, float, float] = (0.55, 0.0, 0.12)
    expert_speed: float = 0.004
    reference_speed: float = 0.006
    peg_rgba: tuple[float, float, float, float] = (0.85, 0.9, 0.95, 1.0)
    # A wider part the pads hold (half x, half y, length), above a connector of
    # peg_half_width that goes in (insert_HDMI's plug housing); None: one uniform peg.
    housing: tuple[float, float, float] | None = None
    pre_grasp_gap: float = 0.004  # m per finger between the open pads and the peg

    def held_half_width(self) -> float:
        """Half the width of the part the pads hold, across the pads."""
        if self.housing:
            return self.housing[1]
        return self.peg_half_width[0 if self.round_peg else 1]

    @property
    def tip_to_grasp(self) -> float:
        return self.peg_length - self.grasp_from_top

    def peg_shapes(self) -> tuple[Shape, ...]:
        """The peg's shapes in its body frame (centred on the peg's length, z towards the
        tip, as the grasp frame's z)."""
        if self.round_peg:
            return (Shape(Cylinder(self.peg_half_width[0], self.peg_length), rgba=self.peg_rgba),)
        hx, hy = self.peg_half_width
        if self.housing is None:
            return (Shape(Box((hx, hy, self.peg_length / 2.0)), rgba=self.peg_rgba),)
        gx, gy, glen = self.housing
        tip_len = self.peg_length - glen
        tip = self.peg_length / 2.0
        return (Shape(Box((hx, hy, tip_len / 2.0)), Pose([0, 0, tip - tip_len / 2.0]),
                      rgba=(0.75, 0.75, 0.78, 1.0)),
                Shape(Box((gx, gy, glen / 2.0)), Pose([0, 0, tip - tip_len - glen / 2.0]),
                      rgba=self.peg_rgba))

    def grip_opening(self) -> float:
        """Finger command for the pre-phase grasp: the held part's half width across the
        pads minus the squeeze that gives grip_force."""
        return max(0.0, self.held_half_width() - self.grip_force / GRIP_STIFFNESS)


@lru_cache(maxsize=256)  # judged every step: once per episode is enough
def hole_frame(spec: InsertionSpec, slot_x: float, slot_y: float, incline: float) -> Pose:
    c = spec.hole_centre
    return Pose([c[0] + slot_x, c[1] + slot_y, c[2]],
                Rotation.from_euler("y", incline).as_quat()).frozen()


@lru_cache(maxsize=16)  # every episode's scene has the same block: made once per spec
def block_shapes(spec: InsertionSpec) -> tuple[Shape, ...]:
    """Walls around a rectangular hole with a 45-degree chamfer at its entrance, in the hole
    frame (top face at z = 0). Each side is one wall below the chamfer, one beside it and
    one slab whose face is the chamfer; the +y/-y sides are the +x side turned about z, with
    their own hole half width."""
    w, d, c, t = spec.block_half, spec.block_depth, spec.chamfer, 0.002
    colour = (0.3, 0.35, 0.45, 1.0)
    s2 = np.sqrt(2.0)
    shapes = []
    for k in range(4):
        h = spec.hole_half[k % 2]  # sides 0, 2 bound x; sides 1, 3 bound y
        side = [
            (Box(((w - h) / 2, w, (d - c) / 2)), Pose([(h + w) / 2, 0.0, -(d + c) / 2])),
            (Box(((w - h - c) / 2, w, c / 2)), Pose([(h + c + w) / 2, 0.0, -c / 2])),
            (Box((c / s2, w, t)), Pose.from_euler([h + c / 2 + t / s2, 0.0, -c / 2 - t / s2],
                                                      [0.0, -np.pi / 4, 0.0])),
        ]
        turn = Pose.from_euler([0, 0, 0], [0.0, 0.0, k * np.pi / 2])
        shapes += [Shape(box, (turn * pose).frozen(), colour) for box, pose in side]
    return tuple(shapes)


def peg_in_ee(spec: InsertionSpec, pitch: float = 0.0) -> Pose:
    """The peg frame in the grasp frame: the tip along the fingers, z pointing back up the
    fingers; pitch turns it in the pads' plane (about the closing axis y)."""
    return (Pose(q=Rotation.from_euler("y", pitch).as_quat()) *
            Pose([0.0, 0.0, spec.tip_to_grasp], Rotation.from_euler("x", np.pi).as_quat()))


@lru_cache(maxsize=16)
def peg_body_offset(spec: InsertionSpec) -> Pose:
    """The peg body's frame in the peg (tip) frame: its centre, z pointing to the tip."""
    return Pose([0.0, 0.0, spec.peg_length / 2.0],
                Rotation.from_euler("x", np.pi).as_quat()).frozen()


class InsertionScript(ScriptedPolicy):
    """Align over the (believed) hole, then advance along its axis.

    privileged (expert): the true hole and the peg's true pose in the hand, every step; backs
    off and re-centres if the peg stops advancing at the entrance (contact-aware).
    reference: the hole from a biased, noisy estimate and the peg assumed where it was
    grasped, nominally; fixed speed, no reaction to contact (contact-blind).
    """

    def __init__(self, task: "Insertion", ep: Episode, sim: SimAdapter | None, hole: Pose,
                 peg_in_ee: Pose, speed: float, chunk_size: int = 8) -> None:
        super().__init__(chunk_size)
        self.task, self.ep, self.sim, self.hole, self.speed = task, ep, sim, hole, speed
        self.spec = task.spec
        self.grip = self.spec.grip_opening()
        self.peg_in_ee = peg_in_ee
        self.best_depth, self.stalled, self.backing_off = -1.0, 0, False
        self.hole_inv = hole.inv()
        self._turn_target: tuple[Pose, np.ndarray] | None = None  # (peg_in_ee, its q)

    def update(self, obs: Observation) -> None:
        self.keep_tighter_grip(obs.robot.gripper_command)
        if self.sim is None:
            return
        # privileged: the peg's real pose in the hand, and whether it is still advancing
        peg = self.task.peg_pose(self.sim)
        self.peg_in_ee = obs.robot.ee_pose.inv() * peg
        depth = -self.hole_inv.apply(peg.p)[2]
        if self._advancing(obs.robot.ee_pose):  # only a push that gets nowhere is a jam
            self.stalled = self.stalled + 1 if depth < self.best_depth + 5e-4 else 0
        self.best_depth = max(self.best_depth, depth)
        if self.stalled > 3 and depth < 0.005:  # jammed on the rim: back off, re-centre
            self.backing_off, self.stalled = True, -6
        elif self.stalled == 0:
            self.backing_off = False

    def _tip(self, ee: Pose) -> tuple[Pose, np.ndarray]:
        peg = ee * self.peg_in_ee
        return peg, self.hole_inv.apply(peg.p)

    def _advancing(self, ee: Pose, peg_tip: tuple[Pose, np.ndarray] | None = None) -> bool:
        peg, tip = peg_tip or self._tip(ee)
        # Centred enough to go down: the rest is corrected on the way (the goal is on the
        # axis), and a tighter gate stutters on the tracking error of a moving arm.
        aligned = (np.linalg.norm(tip[:2]) < 1e-3
                   and rotation_distance(peg.q, self.hole.q) < np.deg2rad(1.5))
        return bool(aligned or -tip[2] > 0.002)

    def rule(self, ee: Pose, gripper_command: float) -> np.ndarray:
        grip = self.settle_grip(gripper_command, self.grip)
        if grip is not None:
            return grip
        peg, tip = self._tip(ee)
        goal = np.array([0.0, 0.0, min(tip[2], self.spec.approach_height)])
        if self._advancing(ee, (peg, tip)):
            # on towards the target depth; deeper than it (pushed there by another policy,
            # or believed shallower than it is), it holds: a peg in is never pulled back
            goal = np.array([0.0, 0.0, min(tip[2], max(-self.spec.target_depth,
                                                       tip[2] - self.speed))])
        if self.backing_off:
            goal = np.array([0.0, 0.0, self.spec.approach_height])
        return np.concatenate([self._move_tip(ee, goal, peg.p), [self.grip]])

    def _move_tip(self, ee: Pose, goal: np.ndarray, tip_now: np.ndarray) -> np.ndarray:
        """A delta_ee motion that turns the peg towards the hole's axis about its tip (now
        at tip_now) and moves the tip towards goal (hole frame), each capped per step.
        Turning about the grasp instead would swing the tip by lever x angle into the rim."""
        turn = rotation_delta(ee.q, self._target_q())
        angle = norm(turn)
        if angle > MAX_TURN:
            turn = turn * (MAX_TURN / angle)
        q_next = apply_delta_rotation(ee.q, turn)
        move = self.hole.apply(goal) - tip_now
        dist = norm(move)
        cap = max(self.speed, 0.004)
        if dist > cap:
            move = move * (cap / dist)
        ee_next = (tip_now + move) - Pose(q=q_next).rotate(self.peg_in_ee.p)
        return np.concatenate([ee_next - ee.p, turn])

    def _target_q(self) -> np.ndarray:
        """The grasp orientation that puts the peg on the hole's axis (changes only when
        update() re-measures the peg in the hand)."""
        if self._turn_target is None or self._turn_target[0] is not self.peg_in_ee:
            self._turn_target = (self.peg_in_ee, (self.hole * self.peg_in_ee.inv()).q)
        return self._turn_target[1]


def insertion_perception(hole_std: float, incline_std: float = 0.0,
                         peg_pitch_std: float = 0.0) -> Perception:
    """A camera's hole estimate, off per episode in the hole's plane (and in its incline,
    about the hole frame's y), and its estimate of the peg's tilt in the hand (about the
    pads' closing axis, the peg body's y)."""
    errors = {"block": BodyError(position_std=(hole_std, hole_std, 0.0),
                                 angle_std=(0.0, incline_std, 0.0))}
    if peg_pitch_std:
        errors["peg"] = BodyError(angle_std=(0.0, peg_pitch_std, 0.0))
    return Perception(bodies=errors)


class Insertion(Task):
    """Base of the insertion tasks; subclasses set spec, name, horizon, slip_limit, sample."""

    spec: InsertionSpec
    held_object = "peg"
    # the grip at the grasp; the rim or chamfer meeting the tip shows as shear on the pads
    decision_events = ("grasp", "shear")
    perception = insertion_perception(hole_std=0.0025)  # m: a camera's hole estimate

    # Randomisation read by the shared code: slot_x, slot_y, incline, offset_x, offset_y,
    # pitch (the peg's tilt in the hand), start_tilt (how far the hand-over peg is from the
    # hole axis, about y).
    def scene(self, params: dict) -> Scene:
        spec = self.spec
        block = Body("block", block_shapes(spec), self.hole(params))
        peg_pose = self.handover_ee(params) * self.peg_in_hand(params) * peg_body_offset(spec)
        peg = Body("peg", spec.peg_shapes(), peg_pose,
                   mass=spec.peg_mass, friction=spec.peg_friction)
        return Scene(bodies=(TABLE, block, peg))

    def hole(self, params: dict) -> Pose:
        return hole_frame(self.spec, params["slot_x"], params["slot_y"],
                          params.get("incline", 0.0))

    def peg_in_hand(self, params: dict) -> Pose:
        return peg_in_ee(self.spec, params.get("pitch", 0.0))

    def handover_ee(self, params: dict) -> Pose:
        """The grasp pose that would put a straight-held peg's tip offset and
        approach_height above the entrance, its axis start_tilt off the hole's (0: along
        it). A pitched peg (the grasp's own error) is turned from there about the grasp."""
        tilt = Pose(q=Rotation.from_euler("y", params.get("start_tilt", 0.0)).as_quat())
        tip = np.array([params["offset_x"], params["offset_y"], self.spec.approach_height])
        peg = self.hole(params) * Pose(tip) * tilt
        return peg * peg_in_ee(self.spec).inv()

    def pre_phase(self, sim: SimAdapter, ep: Episode) -> None:
        # The peg starts between the open fingers (the scene puts it there); closing on it is
        # the grasp. It falls a little until the pads catch it, as it would from a rack.
        spec = self.spec
        ee = self.handover_ee(ep.params)
        sim.reset_robot(ee, spec.held_half_width() + spec.pre_grasp_gap)
        sim.set_body_pose("peg", ee * self.peg_in_hand(ep.params) * peg_body_offset(spec))
        for _ in range(3):
            sim.step([0, 0, 0, 0, 0, 0, spec.grip_opening()])
        sim.hold(3)

    # -------------------------------------------------------------- judging
    def peg_pose(self, sim: SimAdapter) -> Pose:
        """The peg (tip) frame in the world."""
        return sim.state().bodies["peg"].pose * peg_body_offset(self.spec).inv()

    def in_hole(self, sim: SimAdapter, ep: Episode) -> tuple[float, float, float]:
        """(depth of the tip past the entrance, lateral error of the peg axis at the entrance
        plane, tilt of the peg axis to the hole axis)."""
        peg = self.hole(ep.params).inv() * self.peg_pose(sim)
        axis = peg.axis(2)
        tilt = float(np.arccos(np.clip(axis[2], -1.0, 1.0)))
        entrance = peg.p
        if abs(axis[2]) > 1e-6:
            entrance = entrance - axis * (entrance[2] / axis[2])
        return float(-peg.p[2]), float(np.linalg.norm(entrance[:2])), tilt


    def success(self, sim: SimAdapter, ep: Episode) -> bool:
        depth, lateral, tilt = self.in_hole(sim, ep)
        return bool(depth > self.spec.success_depth and lateral < self.spec.lateral_tol
                    and tilt < self.spec.tilt_tol and self.slip(sim, ep) < self.slip_limit)

    def progress(self, sim: SimAdapter, ep: Episode) -> float:
        spec = self.spec
        depth, lateral, tilt = self.in_hole(sim, ep)
        align = 1.0 - np.clip(lateral / spec.lateral_tol, 0.0, 1.0)
        advance = np.clip((depth + spec.approach_height) /
                          (spec.success_depth + spec.approach_height), 0.0, 1.0)
        return float(0.3 * align + 0.7 * advance * (tilt < spec.tilt_tol))

    # -------------------------------------------------------------- policies
    def expert(self, sim: SimAdapter, ep: Episode) -> ScriptedPolicy:
        return InsertionScript(self, ep, sim, self.hole(ep.params),
                               self.peg_in_hand(ep.params), speed=self.spec.expert_speed)

    def reference(self, sim: SimAdapter, ep: Episode, belief: SceneEstimate,
                  rng: np.random.Generator) -> ScriptedPolicy:
        # the hole where the estimate puts the block (the block's frame is the hole's),
        # the peg where the estimate puts it in the hand
        hand = sim.perceived_robot().ee_pose
        peg_in_hand = hand.inv() * belief.poses["peg"] * peg_body_offset(self.spec).inv()
        return InsertionScript(self, ep, None, belief.poses["block"], peg_in_hand,
                               speed=self.spec.reference_speed)

    def believed_in_hand(self, params: dict) -> Pose:
        """The peg as the pre-phase put it between the pads: its tilt in the hand (insert_
        HDMI's grasp pitch) is what the camera saw before the pads closed, up to the
        task's error; how it settled as the pads caught it is not seen."""
        return self.peg_in_hand(params) * peg_body_offset(self.spec)

