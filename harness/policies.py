"""Scripted chunking policies: the shape shared by every task's expert and frozen reference,
and the motion pieces their rules are made of.

A scripted policy is a per-step rule of the robot's own state (and of whatever the policy
believes about the world). A chunk is that rule rolled forward on the policy's prediction of
its own motion, the way a VLA emits H future actions from one observation.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterator

import numpy as np

from harness.kernel.chunk import ActionChunk
from harness.kernel.geometry import Pose, apply_delta_rotation, norm, rotation_delta
from harness.kernel.types import GRIPPER_MAX, Observation

# How much wider than its own grip a command may be before a script tightens first.
GRIP_SLACK = 1e-4  # m
# How much wider than the grip an opening must be to count as a release.
RELEASE_MARGIN = 0.002  # m
# How much tighter than its own grasp a script will come to hold what it sees itself
# holding: a visual policy keeps grips within the range its demonstrations showed. Without
# the cap, a tightening residual re-added on every replanned step would be adopted step
# after step and close the gripper fully within one chunk.
MAX_ADOPTED_TIGHTENING = 0.005  # m


def move_towards(current: Pose, target: Pose, max_step: float, max_rot: float) -> np.ndarray:
    """The first 6 numbers of a delta_ee action moving current towards target, with the
    translation and rotation capped per step (straight line, shortest rotation)."""
    d = target.p - current.p
    dist = norm(d)
    if dist > max_step:
        d = d * (max_step / dist)
    r = rotation_delta(current.q, target.q)
    ang = norm(r)
    if ang > max_rot:
        r = r * (max_rot / ang)
    return np.concatenate([d, r])


def predict(pose: Pose, action: np.ndarray) -> Pose:
    """Where the grasp frame would be after an action if the robot tracked it exactly
    (how scripted policies extrapolate the steps of a chunk)."""
    return Pose.from_arrays(pose.p + action[:3], apply_delta_rotation(pose.q, action[3:6]))


def approach_gripper(current: float, target: float, rate: float = 0.02) -> float:
    """An absolute gripper command that moves towards target within the per-action limit."""
    return float(current + np.clip(target - current, -rate, rate))


def gripper_only(command: float) -> np.ndarray:
    """An action that holds the arm still and sets the gripper command."""
    return np.array([0, 0, 0, 0, 0, 0, command])


class ChunkPolicy(ABC):
    """Anything that maps an observation to an (H, 7) chunk of delta_ee actions."""

    chunk_size: int = 8

    @abstractmethod
    def act(self, obs: Observation) -> np.ndarray: ...


class ScriptedPolicy(ChunkPolicy):
    """`update` reads the decision's observation (and, for a privileged expert, the world)
    once; `rule` is then a pure function of the predicted robot state, rolled forward."""

    def __init__(self, chunk_size: int = 8) -> None:
        self.chunk_size = chunk_size
        self._grip_floor: float | None = None  # set by keep_tighter_grip
        self._decision = 0  # counts act() calls: a chunk of an older one is stale

    def update(self, obs: Observation) -> None:  # noqa: B027 - optional hook
        """Refresh what the policy knows, once per decision."""

    @abstractmethod
    def rule(self, ee: Pose, gripper_command: float) -> np.ndarray:
        """One delta_ee action from the (predicted) grasp pose and gripper command."""

    def act(self, obs: Observation) -> ActionChunk:
        """The rule rolled forward from this observation, each action computed when it is
        first read (most readers execute the first and never look at the rest)."""
        self.update(obs)
        self._decision = decision = self._decision + 1
        return ActionChunk(self._rolled(obs.robot.ee_pose, obs.robot.gripper_command),
                           self.chunk_size, lambda: self._decision == decision)

    def _rolled(self, ee: Pose, grip: float) -> Iterator[np.ndarray]:
        while True:
            a = np.asarray(self.rule(ee, grip), dtype=float)
            yield a
            ee, grip = predict(ee, a), min(max(float(a[6]), 0.0), GRIPPER_MAX)

    def keep_tighter_grip(self, gripper_command: float) -> None:
        """A held object is held as tight as the policy sees itself holding it: a grip
        made tighter (by another policy's residual) becomes the script's own grip, never
        loosened while it holds the object (as a visual policy conditioned on its gripper
        state would), down to MAX_ADOPTED_TIGHTENING below the grip it first held. Call it
        from `update` while holding; scripts keep `self.grip`. A script's own tightening
        (the expert's, on slip) is not capped."""
        if self._grip_floor is None:
            self._grip_floor = self.grip - MAX_ADOPTED_TIGHTENING
        if gripper_command < self.grip:
            self.grip = max(float(gripper_command), min(self.grip, self._grip_floor))

    @staticmethod
    def settle_grip(gripper_command: float, grip: float) -> np.ndarray | None:
        """Grip before moving: while the command is wider than the script's grip (the
        pre-phase's light contact, or another policy's residual), the arm holds still and
        the gripper closes towards it. None once the command is at the grip."""
        if gripper_command - grip > GRIP_SLACK:
            return gripper_only(approach_gripper(gripper_command, grip))
        return None


class SpotRelease:
    """Letting go of a carried object on its spot, the same for every script that sets an
    object down: the release starts only with the object's base on the spot (an opening
    anywhere else - another policy's residual on the gripper - is not a release and the
    script's grip is restored), and once the gripper has begun to open there it stays open:
    open fully, then back straight up."""

    def __init__(self, spot: np.ndarray, tolerance: float, retreat_speed: float) -> None:
        self.spot = np.asarray(spot, dtype=float)  # where the base should come to rest
        self.tolerance = tolerance  # m, across and above the spot
        self.retreat_speed = retreat_speed
        self.released = False

    def at_spot(self, base: np.ndarray) -> bool:
        return bool(np.linalg.norm(base[:2] - self.spot[:2]) < self.tolerance
                    and base[2] - self.spot[2] < self.tolerance)

    def releasing(self, base: np.ndarray, gripper_command: float, grip: float) -> bool:
        return self.released or (gripper_command > grip + RELEASE_MARGIN and self.at_spot(base))

    def note(self, base: np.ndarray, gripper_command: float, grip: float) -> bool:
        """Once per decision, from the real robot: latch the release once it has begun."""
        if self.releasing(base, gripper_command, grip):
            self.released = True
        return self.released

    @staticmethod
    def let_go(gripper_command: float) -> np.ndarray:
        """The script's own opening, once the object stands on the spot."""
        return gripper_only(approach_gripper(gripper_command, GRIPPER_MAX))

    def action(self, ee: Pose, gripper_command: float) -> np.ndarray:
        """Open fully, then back straight up 3 cm."""
        if gripper_command < GRIPPER_MAX - GRIP_SLACK:
            return self.let_go(gripper_command)
        d = move_towards(ee, Pose(ee.p + [0, 0, 0.03], ee.q), self.retreat_speed, 0.1)
        return np.concatenate([d, [GRIPPER_MAX]])
