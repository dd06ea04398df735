"""Dataclasses that cross module boundaries: contacts, states, observations, records."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any, Literal

import numpy as np

from harness.kernel.geometry import Pose

PadName = Literal["left", "right"]
PADS: tuple[PadName, PadName] = ("left", "right")
CAMERAS = ("head", "wrist")

# Gripper command: absolute finger opening per finger in metres, 0 = closed.
GRIPPER_MAX = 0.039  # q_max of the paper's delta_ee interface
ACTION_DIM = 7  # dx dy dz (m), drx dry drz (rad, world-frame rotation vector), gripper (m)


@dataclass(frozen=True)
class Contact:
    """One contact on a finger pad, expressed in the pad's frame.

    The pad frame has its origin at the centre of the gel surface, z along the surface
    normal pointing out of the gel (towards the grasped object), x along the finger towards
    its tip, y = z cross x.
    """

    body: str  # scene name of the touching body ("robot" for self-contact)
    point: np.ndarray  # (3,) m
    normal: np.ndarray  # (3,) unit, out of the pad towards the object
    penetration: float  # m, >= 0
    normal_force: float  # N, >= 0
    tangential_motion: np.ndarray  # (2,) m over the last control step, object rel. pad
    tangential_force: np.ndarray | None  # (2,) N on the object by the pad; None if unknown


@dataclass(frozen=True)
class ContactPatch:
    """Everything one body does to one pad over the last control step, in the pad's frame:
    what the tactile model is fed. Built by the adapter base from the engine's contacts and
    the body and pad poses, so it means the same in every simulator."""

    body: str
    normal_force: float  # N, total over the body's contacts on this pad
    centroid: np.ndarray  # (3,) m, force-weighted mean contact point
    motion: np.ndarray  # (2,) m, tangential motion of the object's material at the centroid
    twist: float  # rad, the object's rotation about the pad normal over the step
    points: np.ndarray  # (k, 3) m, the engine's contact points
    object_pose: Pose | None  # the body's frame in the pad frame (None: not a scene body)


@dataclass(frozen=True)
class RobotState:
    joint_positions: np.ndarray  # (7,) arm
    ee_pose: Pose  # grasp point between the pads, z along the approach direction
    gripper_opening: float  # m per finger (mean of both), same units as the command
    gripper_command: float  # the last commanded opening
    pad_poses: dict[str, Pose]


@dataclass(frozen=True)
class BodyState:
    pose: Pose
    linear_velocity: np.ndarray
    angular_velocity: np.ndarray


@dataclass(frozen=True)
class SimState:
    """A full, comparable reading of the world (used by restore checks and tasks)."""

    step: int
    robot: RobotState
    bodies: dict[str, BodyState]
    joints: dict[str, float]  # "<articulation>/<link>" -> joint position

    def pose_vector(self) -> np.ndarray:
        """Every pose in one vector (positions and quaternions), for error measurement."""
        parts = [self.robot.ee_pose.as_array(), self.robot.joint_positions,
                 [self.robot.gripper_opening]]
        parts += [self.bodies[k].pose.as_array() for k in sorted(self.bodies)]
        parts += [[self.joints[k]] for k in sorted(self.joints)]
        return np.concatenate([np.asarray(p, dtype=float).reshape(-1) for p in parts])


@dataclass
class Observation:
    """What a method may see at a decision point. Cameras render only when read."""

    step: int
    instruction: str
    robot: RobotState
    contacts: dict[str, list[Contact]]  # raw engine contacts: privileged methods only, else {}
    _render: Callable[[str, int, int], np.ndarray] | None = None
    extras: dict[str, Any] = field(default_factory=dict)
    # the scene as the task's camera-driven estimator sees it (harness.tasks.perception)
    _estimate: Callable[[], Any] | None = None
    _estimate_made: Any = field(default=None, repr=False)
    # Both pads' tactile reading (harness.tactile.sensor.TactileReading): images, markers
    # and the descriptors m and z, each computed only when read.
    tactile: Any = None

    def camera(self, name: str, width: int = 128, height: int = 128) -> np.ndarray:
        if name not in CAMERAS:
            raise ValueError(f"unknown camera {name!r}; valid: {list(CAMERAS)}")
        if self._render is None:
            raise RuntimeError("this observation was made without a renderer")
        return self._render(name, width, height)

    def scene_estimate(self) -> Any:
        """The task's scene estimate now (harness.tasks.perception.SceneEstimate: every
        scene body's estimated pose, the task's estimated sizes): exactly what the scripted
        base's beliefs were made from at the hand-over. Read it before the next step: it is
        made when read, as the cameras are."""
        if self._estimate is None:
            raise RuntimeError("this observation was made without a scene estimate")
        if self._estimate_made is None:
            self._estimate_made = self._estimate()
        return self._estimate_made

    def objects(self) -> np.ndarray:
        """The scene estimate as one vector (SceneEstimate.vector: poses, then sizes)."""
        return self.scene_estimate().vector()

    def proprio(self) -> np.ndarray:
        r = self.robot
        return np.concatenate([r.ee_pose.p, r.ee_pose.q, [r.gripper_opening, r.gripper_command]])


@dataclass
class EpisodeRecord:
    """The outcome of one episode: what the journal stores and the statistics read."""

    task: str
    index: int
    seed: int
    success: bool
    unsafe: bool
    stop_reason: str  # "success" | "horizon" | an early-stop reason | "error"
    steps: int
    progress: float
    seconds: float
    clipped_actions: int = 0
    max_press_mm: float = 0.0
    max_slip_m: float = 0.0
    error: str | None = None
    extras: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict:
        return asdict(self)

    @staticmethod
    def from_dict(d: dict) -> "EpisodeRecord":
        return EpisodeRecord(**d)
