"""What a camera-driven pose estimator makes of a task's scene: one model, declared once per
task, that every non-privileged policy and the scripted base read.

A task declares (`Task.perception`) what its estimator gets wrong:

- a per-episode bias for some bodies (`BodyError`): a hole off by a few mm in its own
  plane, a shelf off along its depth, a key's angle off by some degrees; drawn once per
  episode, in the body's own frame;
- what it cannot see of a body: its tilt (`BodyError.level`: a head camera cannot tell a
  board tilted by 2 degrees), and the held object's offset in the hand (`Task.
  believed_in_hand`: while held it is estimated where the grasp was meant to hold it,
  following the hand);
- sizes it misjudges (`SizeError`: a can's diameter, pulled towards the nominal one);
- per-step jitter on every body (fresh each step, small beside the biases).

Whatever a task does not declare (texture, mass, friction, contact) is not in the estimate
at all. The estimate is a pure function of (task, episode seed, step, the scene's state),
so a restored-state branch sees the same estimate at the same step as the run it left, and
the scripted base's beliefs at the hand-over are exactly what `Observation.objects()`
reports at that step (tests/test_perception.py).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from harness.kernel.geometry import Pose, heading, quat_from_rotvec
from harness.kernel.sim import SimAdapter
from harness.tasks.streams import task_rng

# Per-step jitter of every estimated pose: a tracker's frame-to-frame noise, small beside
# the per-episode biases the tasks declare (which set the reference's difficulty).
JITTER_POSITION = 0.0005  # m, per axis
JITTER_ANGLE = np.deg2rad(0.5)  # rad, per axis


@dataclass(frozen=True)
class BodyError:
    """The estimator's per-episode error about one body, in that body's own frame."""

    position_std: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m, along its x, y, z
    angle_std: tuple[float, float, float] = (0.0, 0.0, 0.0)  # rad, about its x, y, z
    level: bool = False  # its tilt is not seen: the estimate keeps only its heading


@dataclass(frozen=True)
class SizeError:
    """A size the estimator misjudges: nominal + gain x (true - nominal) + N(0, std), per
    episode (gain < 1: sizes are pulled towards the nominal one, as from a coarse image)."""

    param: str  # the episode parameter that holds the true size
    nominal: float
    gain: float = 1.0
    std: float = 0.0


@dataclass(frozen=True)
class Perception:
    bodies: dict[str, BodyError] = field(default_factory=dict)
    sizes: dict[str, SizeError] = field(default_factory=dict)
    # what no camera gives here, for the documentation (e.g. "texture", "mass")
    unseen: tuple[str, ...] = ()


@dataclass(frozen=True)
class SceneEstimate:
    """The estimator's output at one step: every scene body's pose but the table's, and the
    task's estimated sizes."""

    poses: dict[str, Pose]
    sizes: dict[str, float]

    def vector(self) -> np.ndarray:
        """Each pose (position, unit quaternion x y z w with w >= 0) in name order, then each
        size in name order: what a low-dimensional policy takes in."""
        parts = []
        for name in sorted(self.poses):
            pose = self.poses[name]
            parts += [pose.p, pose.q if pose.q[3] >= 0 else -pose.q]
        parts += [np.array([self.sizes[k]]) for k in sorted(self.sizes)]
        return np.concatenate(parts) if parts else np.zeros(0)

    def same_as(self, other: "SceneEstimate") -> bool:
        return (self.poses.keys() == other.poses.keys() and self.sizes == other.sizes
                and bool(np.array_equal(self.vector(), other.vector())))


class EstimatedTask(Protocol):
    """What the estimator needs of a task (harness.tasks.base.Task, which imports this
    module, has it)."""

    name: str
    perception: Perception
    held_object: str | None

    def held_in_hand(self, sim: SimAdapter, ep: Any) -> Pose | None: ...


def _key(name: str) -> int:
    return zlib.crc32(name.encode())


def _perturb(pose: Pose, dp: np.ndarray, drot: np.ndarray) -> Pose:
    """The pose moved by dp and turned by the rotation vector drot, both in its own frame."""
    return pose * Pose.from_arrays(np.asarray(dp, dtype=float), quat_from_rotvec(drot))


def _heading_only(pose: Pose) -> Pose:
    yaw = heading(pose)
    return Pose(pose.p, [0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)])


def estimate(sim: SimAdapter, task: EstimatedTask, ep: Any, step: int, scale: float = 1.0
             ) -> SceneEstimate:
    """The scene as the task's estimator sees it now (`step`: actions since the hand-over).
    `scale` multiplies every error's standard deviation (1: the shared estimate; the
    scripted base's perception_noise setting degrades its own copy)."""
    spec = task.perception
    # the table is the world's, not the scene's (harness.tasks.base.TABLE)
    bodies = {n: b.pose for n, b in sim.state().bodies.items() if n != "table"}
    held = task.held_in_hand(sim, ep)
    if held is not None:
        hand = sim.perceived_robot().ee_pose
        bodies[task.held_object] = hand * held
    jitter = task_rng(task.name, ep.seed, "perception", 1, int(step))
    poses = {}
    for name in sorted(bodies):
        pose = bodies[name]
        err = spec.bodies.get(name)
        if err is not None:
            if err.level:
                pose = _heading_only(pose)
            bias = task_rng(task.name, ep.seed, "perception", 0, _key(name))
            dp = bias.normal(0.0, np.multiply(err.position_std, scale))
            drot = bias.normal(0.0, np.multiply(err.angle_std, scale))
            pose = _perturb(pose, dp, drot)
        dp = jitter.normal(0.0, JITTER_POSITION * scale, 3)
        drot = jitter.normal(0.0, JITTER_ANGLE * scale, 3)
        poses[name] = _perturb(pose, dp, drot)
    sizes = {}
    for name in sorted(spec.sizes):
        s = spec.sizes[name]
        draw = task_rng(task.name, ep.seed, "perception", 2, _key(name)).normal(0.0, s.std * scale)
        sizes[name] = float(s.nominal + s.gain * (ep.params[s.param] - s.nominal) + draw)
    return SceneEstimate(poses, sizes)


def estimate_size(task: Any) -> int:
    """The length of a task's SceneEstimate.vector (7 per scene body but the table, each
    articulation's base and links included, then one per size): the input size of a policy
    that reads it, known before any episode runs."""
    scene = task.scene(task.sample(np.random.default_rng(0)))  # any episode's: same bodies
    bodies = [b for b in scene.bodies if b.name != "table"]
    links = sum(1 + len(a.links) for a in scene.articulations)
    return 7 * (len(bodies) + links) + len(task.perception.sizes)
