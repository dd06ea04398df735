"""Carry a held object to a spot and set it down, written once for grasp_classify and
put_bottle: the object is grasped in the pre-phase (the gripper closes on it where it
stands), and one script lifts it, carries it over the (believed) spot, lowers it until its
base is at the (believed) landing height, opens and backs away.

The tasks differ in their scene, in where the spot is (a goal pad chosen by the object's
texture; a cavity in a shelf) and in what the reference believes about it.
"""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass

import numpy as np

from harness.kernel.geometry import Pose, norm
from harness.kernel.sim import SimAdapter
from harness.kernel.types import GRIPPER_MAX, Observation
from harness.policies import ScriptedPolicy, SpotRelease, move_towards
from harness.tasks.base import GRIP_STIFFNESS, Episode, SetDownTask
from harness.tasks.perception import SceneEstimate

RELEASE_TOLERANCE = 0.004  # m: the base this close to the spot counts as set down on it


@dataclass(frozen=True)
class Spot:
    """Where the object's base centre should come to rest, and how high the object must be
    carried to get there (its base clears everything in between)."""

    base: np.ndarray  # (3,) world
    carry_height: float  # z of the object's base while carrying


class PlaceScript(ScriptedPolicy):
    """Lift, carry, lower, release, retreat.

    privileged (expert): the true spot and the object's true pose in the hand, every step.
    reference: the spot from its own estimate and the object assumed where it was grasped;
    it lowers to the believed height whatever it touches (contact-blind).
    """

    def __init__(self, task: "Placing", ep: Episode, sim: SimAdapter | None, spot: Spot,
                 base_in_ee: np.ndarray, speed: float, grip: float,
                 belief: SceneEstimate | None = None, chunk_size: int = 8) -> None:
        super().__init__(chunk_size)
        self.task, self.ep, self.sim, self.spot, self.speed = task, ep, sim, spot, speed
        self.grip = grip
        self.base_in_ee = base_in_ee  # the object's base centre in the grasp frame
        self.release = SpotRelease(spot.base, RELEASE_TOLERANCE, speed)
        # The grasp's orientation is held all the way: a turn of the hand put in by another
        # policy (a residual) is turned back, not carried to the spot.
        self.hold_q = task.grasp_pose(ep.params).q
        self.belief = belief  # the reference's estimate at the hand-over (None: the expert)

    def _release_grip(self) -> float:
        # The script tightens from the pre-phase's grip and holds its own; it opens only
        # with the object set down on the spot (SpotRelease): wider than either is a release.
        return max(self.grip, self.ep.data["grip"])

    def _releasing(self, ee: Pose, gripper_command: float) -> bool:
        return self.release.releasing(ee.apply(self.base_in_ee), gripper_command,
                                      self._release_grip())

    def update(self, obs: Observation) -> None:
        ee = obs.robot.ee_pose
        if self.release.note(ee.apply(self.base_in_ee), obs.robot.gripper_command,
                             self._release_grip()):
            return
        self.keep_tighter_grip(obs.robot.gripper_command)
        if self.sim is not None:
            self.base_in_ee = ee.inv().apply(self.task.object_base(self.sim, self.ep))
        else:  # a camera policy re-decides where it is going from what it sees now
            self.spot = self.task.revise_spot(self.belief, self.spot, ee.apply(self.base_in_ee))
            self.release.spot = np.asarray(self.spot.base, dtype=float)

    def rule(self, ee: Pose, gripper_command: float) -> np.ndarray:
        if self._releasing(ee, gripper_command):  # open fully, then back straight up
            return self.release.action(ee, gripper_command)
        grip = self.settle_grip(gripper_command, self.grip)
        if grip is not None:  # tighten to the script's grip first
            return grip
        base = ee.apply(self.base_in_ee)
        off = norm(base[:2] - self.spot.base[:2])
        if off > 0.01:
            # straight up to the carry height first, then across at it
            if self.spot.carry_height - base[2] > 0.005:
                goal = np.array([base[0], base[1], self.spot.carry_height])
            else:
                goal = np.array([*self.spot.base[:2], self.spot.carry_height])
        elif off > 0.0025:
            goal = self.spot.base + [0, 0, 0.01]  # down to just above the spot, centring
        else:
            goal = self.spot.base  # centred: set it down and let go
            if base[2] - goal[2] < 0.0015:
                return self.release.let_go(gripper_command)
        target = Pose(ee.p + (goal - base), self.hold_q)
        d = move_towards(ee, target, self.speed, 0.1)
        return np.concatenate([d, [self.grip]])


class Placing(SetDownTask):
    """Base of the placing tasks: subclasses give the scene, the spot, the grasp and the
    object's base; success is the object resting at the spot, upright, released."""

    held_object = "object"
    slip_limit = 0.04
    place_tolerance = (0.02, 0.02)  # |x|, |y| of the base from the spot's centre
    height_tolerance = 0.01
    tilt_tolerance = np.deg2rad(15.0)
    grip_force = 15.0  # N per pad, the pre-phase's grasp
    expert_grip_force = 15.0  # N per pad the expert closes to (it knows the object's weight)
    reference_grip_force = 15.0
    expert_speed = 0.01
    reference_speed = 0.015

    @abstractmethod
    def object_half_width(self, params: dict) -> float:
        """Half the object's width across the pads at the grasp."""

    @abstractmethod
    def base_offset(self, params: dict) -> float:
        """Distance from the object's body origin down its axis to its base."""

    @abstractmethod
    def grasp_pose(self, params: dict) -> Pose: ...

    @abstractmethod
    def spot(self, params: dict) -> Spot:
        """The true spot."""

    @abstractmethod
    def believed_spot(self, ep: Episode, belief: SceneEstimate, rng: np.random.Generator
                      ) -> Spot:
        """Where the contact-blind reference thinks the spot is, from the hand-over's
        estimate (`rng`: its own guesses)."""

    def revise_spot(self, belief: SceneEstimate, spot: Spot, base_now: np.ndarray) -> Spot:
        """The reference's spot at a decision, from where it sees the object now (its
        base, as it believes it hangs in the hand). By default the first belief stands."""
        return spot

    def grip_for(self, params: dict, force: float) -> float:
        """The finger command that squeezes the object with force (N per pad)."""
        return max(0.0, self.object_half_width(params) - force / GRIP_STIFFNESS)

    def pre_phase(self, sim: SimAdapter, ep: Episode) -> None:
        half = self.object_half_width(ep.params)
        grip = self.grip_for(ep.params, self.grip_force)
        ep.data["grip"] = grip
        sim.hold(5)  # let the object settle where it stands
        sim.reset_robot(self.grasp_pose(ep.params), min(GRIPPER_MAX, half + 0.008))
        for _ in range(4):
            sim.step([0, 0, 0, 0, 0, 0, grip])
        sim.hold(2)
        ep.data["start_offset"] = (self.object_base(sim, ep) - self.spot(ep.params).base).tolist()

    # -------------------------------------------------------------- judging
    def object_pose(self, sim: SimAdapter) -> Pose:
        return sim.state().bodies["object"].pose

    def object_base(self, sim: SimAdapter, ep: Episode) -> np.ndarray:
        """The object's base centre in the world."""
        return self.object_pose(sim).apply([0.0, 0.0, -self.base_offset(ep.params)])

    def placed(self, sim: SimAdapter, ep: Episode) -> tuple[np.ndarray, float]:
        """(base offset from the spot, tilt from upright)."""
        spot = self.spot(ep.params)
        pose = self.object_pose(sim)
        base = self.object_base(sim, ep)
        tilt = float(np.arccos(np.clip(pose.axis(2)[2], -1.0, 1.0)))
        return base - spot.base, tilt


    def touching_pads(self, sim: SimAdapter) -> bool:
        return self.touching_a_pad(sim, "object")

    def success(self, sim: SimAdapter, ep: Episode) -> bool:
        off, tilt = self.placed(sim, ep)
        speed = np.linalg.norm(sim.state().bodies["object"].linear_velocity)
        return bool(abs(off[0]) < self.place_tolerance[0] and abs(off[1]) < self.place_tolerance[1]
                    and abs(off[2]) < self.height_tolerance and tilt < self.tilt_tolerance
                    and speed < 0.02 and not self.touching_pads(sim))

    def landed_on_spot(self, sim: SimAdapter, ep: Episode) -> bool:
        off, _ = self.placed(sim, ep)
        return bool(np.linalg.norm(off[:2]) < 0.05 and abs(off[2]) < 0.03)

    def let_go_away(self, sim: SimAdapter, ep: Episode) -> str:
        # set down somewhere else if the policy opened the gripper; a drop if it fell out
        # of a closed grip
        return "misplaced" if sim.gripper_command > ep.data["grip"] + 0.002 else "dropped"

    def progress(self, sim: SimAdapter, ep: Episode) -> float:
        off, tilt = self.placed(sim, ep)
        start = np.asarray(ep.data["start_offset"])
        closer = 1.0 - np.clip(np.linalg.norm(off) / max(np.linalg.norm(start), 1e-6), 0.0, 1.0)
        upright = 1.0 - np.clip(tilt / self.tilt_tolerance, 0.0, 1.0)
        done = 0.1 if self.success(sim, ep) else 0.0
        return float(0.9 * closer * upright + done)

    # -------------------------------------------------------------- policies
    def expert(self, sim: SimAdapter, ep: Episode) -> ScriptedPolicy:
        base_in_ee = sim.state().robot.ee_pose.inv().apply(self.object_base(sim, ep))
        return PlaceScript(self, ep, sim, self.spot(ep.params), base_in_ee, self.expert_speed,
                           self.grip_for(ep.params, self.expert_grip_force))

    def reference(self, sim: SimAdapter, ep: Episode, belief: SceneEstimate,
                  rng: np.random.Generator) -> ScriptedPolicy:
        # the object where the estimate puts it in the hand, the spot from the estimate
        hand = sim.perceived_robot().ee_pose
        base = belief.poses["object"].apply([0.0, 0.0, -self.base_offset(ep.params)])
        return PlaceScript(self, ep, None, self.believed_spot(ep, belief, rng),
                           hand.inv().apply(base), self.reference_speed,
                           self.grip_for(ep.params, self.reference_grip_force), belief)

    def believed_in_hand(self, params: dict) -> Pose:
        """Standing where the scene put it, grasped where the pre-phase aimed."""
        return self.grasp_pose(params).inv() * self.scene_pose(params)

    @abstractmethod
    def scene_pose(self, params: dict) -> Pose:
        """The object's body pose where the scene put it."""

