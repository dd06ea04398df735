"""The task base class: the lifecycle every task shares, written against the adapter contract.

A task is one class in one file with a fixed set of hooks (ManiSkill3's pattern): sample the
randomisation from a seeded RNG, describe the scene, run the scripted pre-phase, and judge
the state (success, early stop, progress). The base class runs the lifecycle:

    seed -> sample -> load scene -> settle -> pre-phase -> hand-over

Tasks never ask which simulator they are in; engine differences live in the adapters.
"""

from __future__ import annotations

import zlib
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from adapters.base import GripperModel, SimAdapter
from harness.geometry import Pose, apply_delta_rotation, rotation_delta
from harness.scene import Body, Box, Scene, Shape
from harness.types import GRIPPER_MAX

# The common finger servo's stiffness: scripts turn a grip force into a finger command.
GRIP_STIFFNESS = GripperModel().stiffness

TABLE = Body("table", (Shape(Box((0.45, 0.6, 0.02)), rgba=(0.55, 0.45, 0.35, 1.0)),),
             Pose([0.45, 0.0, -0.02]), friction=1.0)


def task_rng(task: str, seed: int, stream: str) -> np.random.Generator:
    """Independent, named random streams per (task, seed): the reset and each policy's
    perception noise never share draws, so changing one cannot shift another."""
    return np.random.default_rng([zlib.crc32(task.encode()), zlib.crc32(stream.encode()),
                                  int(seed)])


@dataclass
class Episode:
    """What a task knows about the episode in progress (privileged: not for methods)."""

    task: str
    seed: int
    params: dict[str, Any]
    handover_step: int = 0
    grasp_point_in_object: np.ndarray | None = None  # grasp centre at hand-over, object frame
    data: dict[str, Any] = field(default_factory=dict)
    max_slip: float = 0.0


class Task(ABC):
    """Base of every task. Subclasses set the class attributes and implement the hooks."""

    name: str = "abstract"
    instruction: str = ""
    horizon: int = 100  # policy actions after the hand-over
    held_object: str | None = None  # body whose in-hand slip is watched
    slip_limit: float = 0.05  # m; in-hand slip beyond this is unsafe (TASKS.md)

    # -------------------------------------------------------------- hooks
    @abstractmethod
    def sample(self, rng: np.random.Generator) -> dict[str, Any]:
        """The episode's randomisation as plain JSON-able data."""

    @abstractmethod
    def scene(self, params: dict[str, Any]) -> Scene: ...

    @abstractmethod
    def pre_phase(self, sim: SimAdapter, ep: Episode) -> None:
        """Scripted approach (and grasp) that ends at the hand-over state."""

    @abstractmethod
    def success(self, sim: SimAdapter, ep: Episode) -> bool: ...

    @abstractmethod
    def progress(self, sim: SimAdapter, ep: Episode) -> float:
        """Dense progress in [0, 1]."""

    def early_stop(self, sim: SimAdapter, ep: Episode) -> str | None:
        """A reason to end the episode as unsafe, or None. Subclasses extend this."""
        slip = self.slip(sim, ep)
        ep.max_slip = max(ep.max_slip, slip)
        if slip > self.slip_limit:
            return "slip"
        return None

    # -------------------------------------------------------------- lifecycle
    def reset(self, sim: SimAdapter, seed: int) -> Episode:
        params = self.sample(task_rng(self.name, seed, "reset"))
        ep = Episode(self.name, int(seed), params)
        sim.load_scene(self.scene(params))
        self.pre_phase(sim, ep)
        sim.begin_policy()
        ep.handover_step = sim.step_count
        if self.held_object is not None:
            s = sim.state()
            ep.grasp_point_in_object = s.bodies[self.held_object].pose.inv().apply(
                s.robot.ee_pose.p)
        return ep

    # -------------------------------------------------------------- shared measures
    def slip(self, sim: SimAdapter, ep: Episode) -> float:
        """In-hand slip (m): how far the object's material point that sat at the grasp
        centre at the hand-over has slid away from the grasp centre. Turning about the
        grasp centre is not slip; sliding along or out of the pads is."""
        if ep.grasp_point_in_object is None:
            return 0.0
        s = sim.state()
        point = s.bodies[self.held_object].pose.apply(ep.grasp_point_in_object)
        return float(np.linalg.norm(point - s.robot.ee_pose.p))

    @staticmethod
    def touching_a_pad(sim: SimAdapter, body: str) -> bool:
        return any(c.body == body for pad in ("left", "right") for c in sim.contacts(pad))

    @staticmethod
    def touching_both_pads(sim: SimAdapter, body: str) -> bool:
        return all(any(c.body == body for c in sim.contacts(pad)) for pad in ("left", "right"))


# ------------------------------------------------------------------ motion primitives
def move_towards(current: Pose, target: Pose, max_step: float, max_rot: float) -> np.ndarray:
    """The first 6 numbers of a delta_ee action moving current towards target, with the
    translation and rotation capped per step (straight line, shortest rotation)."""
    d = target.p - current.p
    dist = np.linalg.norm(d)
    if dist > max_step:
        d = d * (max_step / dist)
    r = rotation_delta(current.q, target.q)
    ang = np.linalg.norm(r)
    if ang > max_rot:
        r = r * (max_rot / ang)
    return np.concatenate([d, r])


def predict(pose: Pose, action: np.ndarray) -> Pose:
    """Where the grasp frame would be after an action if the robot tracked it exactly
    (how scripted policies extrapolate the steps of a chunk)."""
    return Pose(pose.p + action[:3], apply_delta_rotation(pose.q, action[3:6]))


def scripted_servo(sim: SimAdapter, target: Pose, gripper: float, max_step: float = 0.02,
                   max_rot: float = 0.15, tol: float = 1e-3, max_steps: int = 60) -> int:
    """Drive the grasp frame to target through the contract (used by pre-phases)."""
    for n in range(max_steps):
        ee = sim.state().robot.ee_pose
        a = move_towards(ee, target, max_step, max_rot)
        if np.linalg.norm(a[:3]) < tol and np.linalg.norm(a[3:]) < 0.01:
            return n
        sim.step(np.concatenate([a, [gripper]]))
    return max_steps


__all__ = ["Episode", "Task", "TABLE", "GRIP_STIFFNESS", "GRIPPER_MAX", "task_rng",
           "move_towards", "predict", "scripted_servo"]
