"""Scripted chunking policies: the shape shared by every task's expert and frozen reference.

A scripted policy is a per-step rule of the robot's own state (and of whatever the policy
believes about the world). A chunk is that rule rolled forward on the policy's prediction of
its own motion, the way a VLA emits H future actions from one observation.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from harness.geometry import Pose
from harness.tasks.base import predict
from harness.types import GRIPPER_MAX, Observation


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

    def update(self, obs: Observation) -> None:  # noqa: B027 - optional hook
        """Refresh what the policy knows, once per decision."""

    @abstractmethod
    def rule(self, ee: Pose, gripper_command: float) -> np.ndarray:
        """One delta_ee action from the (predicted) grasp pose and gripper command."""

    def act(self, obs: Observation) -> np.ndarray:
        self.update(obs)
        ee, grip = obs.robot.ee_pose, obs.robot.gripper_command
        chunk = np.zeros((self.chunk_size, 7))
        for k in range(self.chunk_size):
            a = np.asarray(self.rule(ee, grip), dtype=float)
            chunk[k] = a
            ee, grip = predict(ee, a), float(np.clip(a[6], 0.0, GRIPPER_MAX))
        return chunk


def approach_gripper(current: float, target: float, rate: float = 0.02) -> float:
    """An absolute gripper command that moves towards target within the per-action limit."""
    return float(current + np.clip(target - current, -rate, rate))
