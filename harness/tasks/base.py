"""The task base class: the lifecycle every task shares, written against the adapter contract.

A task is one class in one file with a fixed set of hooks (ManiSkill3's pattern): sample the
randomisation from a seeded RNG, describe the scene, run the scripted pre-phase, and judge
the state (success, early stop, progress). The base class runs the lifecycle:

    seed -> sample -> load scene -> settle -> pre-phase -> hand-over

Tasks never ask which simulator they are in; engine differences live in the adapters.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from harness.kernel.geometry import Pose
from harness.kernel.robot import GripperModel
from harness.kernel.scene import Body, Box, Scene, Shape
from harness.kernel.sim import SimAdapter
from harness.kernel.types import GRIPPER_MAX, PADS
from harness.policies import ScriptedPolicy, move_towards
from harness.tasks.perception import Perception, SceneEstimate
from harness.tasks.streams import task_rng

# The common finger servo's stiffness: scripts turn a grip force into a finger command.
GRIP_STIFFNESS = GripperModel().stiffness

TABLE = Body("table", (Shape(Box((0.45, 0.6, 0.02)), rgba=(0.55, 0.45, 0.35, 1.0)),),
             Pose([0.45, 0.0, -0.02]), friction=1.0)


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
    # The contact events (harness.runtime.episode.events) at which touch may change the outcome:
    # the decision points of branch collection and of a deployed ViTaR. Each task keeps
    # the kinds where its touch-aware correction lies (chosen on training seeds).
    decision_events: tuple[str, ...] = ("grasp", "touch_onset", "touch_loss", "shear", "load")
    # What the camera-driven estimator gets wrong about this task's scene
    # (harness.tasks.perception): every non-privileged policy and the reference read it.
    perception: Perception = Perception()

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

    @abstractmethod
    def expert(self, sim: SimAdapter, ep: Episode) -> ScriptedPolicy:
        """The privileged scripted expert, from the hand-over state (reads the world)."""

    @abstractmethod
    def reference(self, sim: SimAdapter, ep: Episode, belief: SceneEstimate,
                  rng: np.random.Generator) -> ScriptedPolicy:
        """The contact-blind reference. Its beliefs about the scene come only from `belief`,
        the estimate at the hand-over (what `Observation.objects()` reports then), and its
        own hand; `rng` is for its own guesses (never for perception). It never reads
        contact; `sim` is given for its proprioception."""

    def believed_in_hand(self, params: dict[str, Any]) -> Pose | None:
        """The held object's body pose in the grasp frame where the grasp was meant to hold
        it: while held, the estimator places it there, following the hand (an in-hand
        offset is not seen). None: the held object stays in view (its true pose)."""
        return None

    def held_in_hand(self, sim: SimAdapter, ep: Episode) -> Pose | None:
        """believed_in_hand while the held object is in the hand (a pad touches it and it
        has not been set down), else None."""
        if self.held_object is None or ep.data.get("released") \
                or not self.touching_a_pad(sim, self.held_object):
            return None
        return self.believed_in_hand(ep.params)

    def early_stop(self, sim: SimAdapter, ep: Episode) -> str | None:
        """A reason to end the episode as unsafe, or None: by default, in-hand slip past
        the limit, then the held object dropped. Subclasses extend this."""
        return self.slip_stop(sim, ep) or self.drop_stop(sim, ep)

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

    # -------------------------------------------------------------- shared judges
    def slip_stop(self, sim: SimAdapter, ep: Episode) -> str | None:
        """"slip" once the in-hand slip passes the task's limit (its maximum is kept)."""
        slip = self.slip(sim, ep)
        ep.max_slip = max(ep.max_slip, slip)
        if slip > self.slip_limit:
            return "slip"
        return None

    def dropped(self, sim: SimAdapter, ep: Episode) -> bool:
        """The held object has left the hand (no pad touches it). Tasks may add to it."""
        return not self.touching_a_pad(sim, self.held_object)

    def drop_stop(self, sim: SimAdapter, ep: Episode) -> str | None:
        return "dropped" if self.dropped(sim, ep) else None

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
        return any(c.body == body for pad in PADS for c in sim.contacts(pad))

    @staticmethod
    def touching_both_pads(sim: SimAdapter, body: str) -> bool:
        return all(any(c.body == body for c in sim.contacts(pad)) for pad in PADS)


class SetDownTask(Task):
    """A task that ends with the held object set down on a spot and let go (the scripts
    let go with harness.policies.SpotRelease). While it is held, the usual slip judge; let
    go on the spot, it is judged at rest by `success` (and `after_release` may still stop
    the episode); let go anywhere else, `let_go_away` says how that ended."""

    @abstractmethod
    def landed_on_spot(self, sim: SimAdapter, ep: Episode) -> bool:
        """The let-go object lies at the spot (not yet judged at rest)."""

    def after_release(self, sim: SimAdapter, ep: Episode) -> str | None:
        return None

    def let_go_away(self, sim: SimAdapter, ep: Episode) -> str:
        return "dropped"

    def early_stop(self, sim: SimAdapter, ep: Episode) -> str | None:
        if ep.data.get("released"):
            return self.after_release(sim, ep)
        if self.touching_a_pad(sim, self.held_object):
            return self.slip_stop(sim, ep)
        if self.landed_on_spot(sim, ep):
            ep.data["released"] = True  # set down at the spot: judged when it is still
            return None
        return self.let_go_away(sim, ep)


# ------------------------------------------------------------------ pre-phase motion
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


__all__ = ["Episode", "Task", "SetDownTask", "TABLE", "GRIP_STIFFNESS", "GRIPPER_MAX", "task_rng",
           "scripted_servo"]
