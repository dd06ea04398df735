"""The engine-hook contract: what a simulator adapter implements, and nothing else.

An adapter subclasses harness.kernel.sim.SimAdapter, the shared controller, which inherits
these hooks and implements the whole simulator contract once over them (the action rule,
arm control, the gripper servo, contact conversion, cameras, snapshots, realism). So an
engine supplies only what only it can: building a scene, teleporting, its kinematics and
actuation, one physics substep, raw contacts, saving and restoring its state, reading
poses and rendering a view.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from contextlib import AbstractContextManager
from dataclasses import dataclass
from typing import Any

import numpy as np

from harness.kernel.geometry import Pose
from harness.kernel.scene import Scene
from harness.kernel.types import SimState

# What an adapter's kinematics hook yields: q -> (grasp pose at q, its Jacobian, lazily).
Kinematics = Callable[[np.ndarray], tuple[Pose, Callable[[], np.ndarray]]]


@dataclass(frozen=True)
class RawContact:
    """A contact as an engine reports it, in the world frame, before pad conversion."""

    body: str
    point: np.ndarray
    normal_out_of_pad: np.ndarray
    penetration: float
    normal_force: float
    tangential_force: np.ndarray | None  # world (3,), force on the object by the pad


class Snapshot:
    """Opaque, process-local handle to a saved full state (engine + Python-side state)."""

    def __init__(self, engine_state: Any, python_state: dict[str, Any]) -> None:
        self.engine_state = engine_state
        self.python_state = python_state


class EngineHooks(ABC):
    """The hooks every adapter implements (SimAdapter calls them; nothing else does).
    Subclasses also declare their engine settings dataclass as `settings`."""

    name: str = "abstract"
    settings: type | None = None  # the engine settings dataclass

    @abstractmethod
    def _build(self, scene: Scene) -> None:
        """Reset the engine and build the robot and the scene."""

    @abstractmethod
    def _set_robot(self, arm_q: np.ndarray, opening: float) -> None:
        """Teleport the arm joints and fingers (zero velocity)."""

    @abstractmethod
    def _kinematics(self) -> AbstractContextManager[Kinematics]:
        """A context in which `at(q)` gives the grasp pose and Jacobian for arm joints q
        (for IK: the engine's state is as before once the context ends)."""

    @abstractmethod
    def _arm_now(self) -> tuple[np.ndarray, Pose, np.ndarray]:
        """The arm joints, the grasp pose and its world-aligned Jacobian (6 x 7), now."""

    @abstractmethod
    def _actuate(self, q_now: np.ndarray, q_target: np.ndarray) -> None:
        """Set the arm's joint targets and step physics for one control period, running
        the gripper servo (config.gripper) on every substep with self.gripper_command.
        Each substep goes through self._substep(), which times it for the benchmarks."""

    @abstractmethod
    def _physics_step(self) -> None:
        """One physics substep, nothing else. _actuate steps physics through _substep."""

    @abstractmethod
    def _raw_contacts(self, pad: str) -> list[RawContact]: ...

    @abstractmethod
    def _engine_snapshot(self) -> Any: ...

    @abstractmethod
    def _engine_restore(self, state: Any) -> None: ...

    @abstractmethod
    def _read_state(self) -> SimState:
        """Read every pose, velocity and joint position from the engine."""

    @abstractmethod
    def _place_body(self, name: str, pose: Pose) -> None:
        """Teleport a dynamic body (zero velocity); KeyError naming the valid bodies."""

    @abstractmethod
    def _render_view(self, eye: np.ndarray, target: np.ndarray, up: np.ndarray,
                     fov_deg: float, width: int, height: int) -> np.ndarray:
        """RGB uint8 (height, width, 3) from a camera at eye looking at target."""

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release engine resources."""

    def release(self, snapshot: Snapshot) -> None:  # noqa: B027 - optional hook
        """Free a snapshot's engine-side memory."""
