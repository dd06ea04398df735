"""The adapter contract: one small synchronous interface that the harness alone depends on.

An adapter knows physics and nothing about tasks or methods. Everything an engine does not
decide for itself lives here once, so the three adapters agree by construction:

- the pad geometry and pad frames (a GelSight-Mini-sized gel on each Panda finger);
- the gripper model: a compliant finger servo, force = k (q_cmd - q) - d qdot, capped,
  so grip force follows the commanded aperture the way a real parallel gripper's does;
- the ``delta_ee`` action rule: translation and a world-frame rotation vector added to the
  *measured* end-effector pose (no target wind-up), gripper as an absolute opening;
- tangential motion of an object relative to a pad, from poses by finite differences
  (never from an engine's reported velocities, see ../shared/design/TACTILE.md).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from harness.geometry import Pose, apply_delta_rotation, quat_conj, quat_mul, quat_to_rotvec
from harness.scene import Scene
from harness.tactile.config import TactileConfig
from harness.tactile.sensor import TactileReading, TactileSensor
from harness.types import (
    ACTION_DIM,
    GRIPPER_MAX,
    PADS,
    Contact,
    ContactPatch,
    RobotState,
    SimState,
)

# Pad frames in the end-effector (grasp point) frame, for a finger opening q: the gel
# surface centre sits at y = +q (left) / -q (right); columns are the pad's x, y, z axes.
PAD_ROTATIONS_IN_EE = {
    "left": np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]]),
    "right": np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]),
}
PAD_SIDE_SIGN = {"left": 1.0, "right": -1.0}
# Gel footprint (half extents along pad x, y) and thickness: GelSight Mini is ~18.6 x 14.3 mm
# of sensing area on a ~4 mm gel; the collision pad is a little longer to cover the tip.
PAD_HALF_LENGTH = 0.0115
PAD_HALF_WIDTH = 0.009
PAD_THICKNESS = 0.004


@dataclass(frozen=True)
class GripperModel:
    """The common compliant finger servo (per finger). Values give ~20 N per cm of squeeze.

    70 N cap: the Panda hand's continuous grasp force.
    """

    stiffness: float = 2000.0  # N/m
    damping: float = 40.0  # N s/m
    max_force: float = 70.0  # N

    def force(self, q_cmd: float, q: float, qdot: float) -> float:
        f = self.stiffness * (q_cmd - q) - self.damping * qdot
        return float(np.clip(f, -self.max_force, self.max_force))


@dataclass(frozen=True)
class Actuation:
    """How a policy action reaches the engine (harness/realism.py sets it; the default is
    the ideal robot: one engine control period per action, no delay, no noise)."""

    ticks_per_action: int = 1  # engine control periods each action is spread over
    latency_ticks: int = 0  # engine periods by which every command is delayed
    ee_noise_m: float = 0.0  # std of the end-effector position a policy perceives

    def __post_init__(self) -> None:
        if self.ticks_per_action < 1 or self.latency_ticks < 0 or self.ee_noise_m < 0:
            raise ValueError(f"invalid actuation {self}: ticks_per_action >= 1, "
                             f"latency_ticks >= 0, ee_noise_m >= 0")


@dataclass(frozen=True)
class AdapterConfig:
    control_hz: float = 20.0  # engine control periods per second (the sensing rate)
    gripper: GripperModel = field(default_factory=GripperModel)
    # Soft-finger torsional friction: a gel touches over a patch, not a point, so it resists
    # twist with torque mu * F_n * this length (~2/3 of a 6 mm patch radius). Rigid point
    # contacts would otherwise let any grasped object pivot freely about the pad normal.
    pad_torsion_length: float = 0.004  # m
    tactile: TactileConfig = field(default_factory=TactileConfig)
    actuation: Actuation = field(default_factory=Actuation)
    # Engine-specific settings (solver iterations, contact softness, ...) go here, so
    # tasks never need to know which simulator they are in.
    engine: dict[str, Any] = field(default_factory=dict)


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


_PAD_QUATS_IN_EE = {pad: Rotation.from_matrix(m).as_quat()
                    for pad, m in PAD_ROTATIONS_IN_EE.items()}


def pad_pose_from_ee(ee: Pose, opening: float, pad: str) -> Pose:
    """Pose of a pad's gel-surface frame, given the grasp frame and the finger opening."""
    return ee * Pose([0.0, PAD_SIDE_SIGN[pad] * opening, 0.0], _PAD_QUATS_IN_EE[pad])


# The Panda's joint limits and the rest posture every adapter's IK pulls towards.
ARM_REST = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785])
ARM_LOWER = np.array([-2.9671, -1.8326, -2.9671, -3.0718, -2.9671, -0.0175, -2.9671])
ARM_UPPER = np.array([2.9671, 1.8326, 2.9671, -0.0698, 2.9671, 3.7525, 2.9671])
GRASP_IN_HAND = 0.105  # the grasp point (between the pads) down the hand's z axis


def dls_joint_step(jac: np.ndarray, err: np.ndarray, q: np.ndarray,
                   null_gain: float = 0.05, damping: float = 1e-2) -> np.ndarray:
    """Damped-least-squares joint step for a 6D world-frame pose error (translation, then
    rotation vector), with a weak pull towards ARM_REST in the null space (keeps the
    redundant elbow tidy). The one arm-control law every adapter uses."""
    pinv = jac.T @ np.linalg.inv(jac @ jac.T + damping ** 2 * np.eye(6))
    null = (np.eye(7) - pinv @ jac) @ (null_gain * (ARM_REST - q))
    return pinv @ err + null


def validate_action(action) -> np.ndarray:
    a = np.asarray(action, dtype=float).reshape(-1)
    if a.shape != (ACTION_DIM,):
        raise ValueError(f"delta_ee action must have {ACTION_DIM} numbers, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action has non-finite values: {a.tolist()}")
    return a


class SimAdapter(ABC):
    """Base class of every simulator adapter. Subclasses implement the engine hooks."""

    name: str = "abstract"

    def __init__(self, config: AdapterConfig | None = None) -> None:
        self.config = config or AdapterConfig()
        self.step_count = 0
        self.gripper_command = GRIPPER_MAX
        self._scene: Scene | None = None
        self._prev_poses: dict[str, Pose] = {}
        # Readings of the current engine state (state, contacts): tasks, safety checks and
        # observations all read them every step. Anything that changes the engine state
        # must call _invalidate().
        self._cache: dict[str, Any] = {}
        self.tactile = TactileSensor(self.config.tactile)
        self.tick_count = 0  # engine control periods (= step_count on the ideal robot)
        self._pending: list[tuple[np.ndarray, float | None]] = []  # delayed tick commands

    # ----------------------------------------------------------------- engine hooks
    @abstractmethod
    def _build(self, scene: Scene) -> None:
        """Reset the engine and build the robot and the scene."""

    @abstractmethod
    def _set_robot(self, arm_q: np.ndarray, opening: float) -> None:
        """Teleport the arm joints and fingers (zero velocity)."""

    @abstractmethod
    def _drive(self, ee_target: Pose) -> None:
        """Step physics for one control period towards ee_target, running the gripper
        servo (GripperModel) on every substep with self.gripper_command."""

    @abstractmethod
    def _raw_contacts(self, pad: str) -> list[RawContact]: ...

    @abstractmethod
    def _engine_snapshot(self) -> Any: ...

    @abstractmethod
    def _engine_restore(self, state: Any) -> None: ...

    @abstractmethod
    def ik(self, ee_pose: Pose) -> np.ndarray:
        """Arm joint positions that put the grasp frame at ee_pose (from the rest pose)."""

    @abstractmethod
    def _read_state(self) -> SimState:
        """Read every pose, velocity and joint position from the engine."""

    @abstractmethod
    def set_body_pose(self, name: str, pose: Pose) -> None:
        """Teleport a dynamic body (zero velocity), e.g. during a scripted reset."""

    @abstractmethod
    def render(self, camera: str, width: int, height: int) -> np.ndarray:
        """RGB uint8 (height, width, 3) from the 'head' or 'wrist' camera."""

    def engine_step(self) -> None:
        """One control period of bare physics (no IK, no servo, no readings): the engine's
        own speed, for benchmarks only."""
        raise NotImplementedError(f"{self.name} has no bare engine step")

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release engine resources."""

    def release(self, snapshot: Snapshot) -> None:  # noqa: B027 - optional hook
        """Free a snapshot's engine-side memory."""

    def _invalidate(self) -> None:
        self._cache.clear()

    # -------------------------------------------------------------- the contract
    def state(self) -> SimState:
        if "state" not in self._cache:
            self._cache["state"] = self._read_state()
        return self._cache["state"]

    def load_scene(self, scene: Scene) -> None:
        """Start from a clean engine (so an episode never depends on the previous one)."""
        self._scene = scene
        self.step_count = self.tick_count = 0
        self.gripper_command = GRIPPER_MAX
        self._pending = []  # no latency in a scripted reset: see begin_policy
        self._build(scene)
        self._remember_poses()
        self.tactile.reset(scene)

    def reset_robot(self, ee_pose: Pose, opening: float = GRIPPER_MAX) -> None:
        opening = float(np.clip(opening, 0.0, GRIPPER_MAX))
        self._set_robot(self.ik(ee_pose), opening)
        self.gripper_command = opening
        self._remember_poses()

    def step(self, action) -> None:
        """Execute one delta_ee action: one control period on the ideal robot; with a
        realism profile, spread over ticks_per_action engine periods, each command
        running latency_ticks periods late."""
        a = validate_action(action)
        act = self.config.actuation
        piece = a[:6] / act.ticks_per_action
        self._pending.extend([(piece, float(a[6]))] * act.ticks_per_action)
        self.step_count += 1
        for _ in range(act.ticks_per_action):
            delta, gripper = self._pending.pop(0)
            self._tick(delta, gripper)

    def _tick(self, delta: np.ndarray, gripper: float | None) -> None:
        """One engine control period towards the grasp pose moved by delta (None keeps
        the gripper command)."""
        ee = self.state().robot.ee_pose
        target = Pose(ee.p + delta[:3], apply_delta_rotation(ee.q, delta[3:6]))
        if gripper is not None:
            self.gripper_command = float(np.clip(gripper, 0.0, GRIPPER_MAX))
        self._remember_poses()
        self._drive(target)
        self.tick_count += 1
        # The gel's stick-slip state advances every period, whoever reads the sensor.
        self.tactile.integrate(self.tick_count, {pad: self.contact_patches(pad) for pad in PADS})

    def begin_policy(self) -> None:
        """The hand-over: from here on commands run latency_ticks late (the ticks until the
        policy's first command arrives hold still). A scripted reset runs without latency,
        as a real robot's reset is not judged: with it, an object placed between open
        fingers would drop for a tick before they start to close."""
        self._pending = [(np.zeros(6), None)] * self.config.actuation.latency_ticks

    def perceived_robot(self) -> RobotState:
        """The robot state a policy observes: the true one on the ideal robot; with a
        realism profile, the end-effector position carries seeded noise."""
        robot = self.state().robot
        std = self.config.actuation.ee_noise_m
        if std <= 0:
            return robot
        noise = np.random.default_rng([self.step_count, 7]).normal(0.0, std, 3)
        return replace(robot, ee_pose=Pose(robot.ee_pose.p + noise, robot.ee_pose.q))

    def hold(self, steps: int = 1) -> None:
        """Zero motion with the current gripper command (settling, waiting)."""
        for _ in range(steps):
            self.step([0, 0, 0, 0, 0, 0, self.gripper_command])

    def contacts(self, pad: str) -> list[Contact]:
        if pad not in PADS:
            raise ValueError(f"unknown pad {pad!r}; valid: {list(PADS)}")
        key = f"contacts:{pad}"
        if key not in self._cache:
            self._cache[key] = self._convert_contacts(pad)
        return list(self._cache[key])

    def _convert_contacts(self, pad: str) -> list[Contact]:
        pad_now = self.state().robot.pad_poses[pad]
        pad_prev = self._prev_poses.get(f"pad:{pad}", pad_now)
        inv_now, inv_prev = pad_now.inv(), pad_prev.inv()
        out = []
        for rc in self._raw_contacts(pad):
            p_local = inv_now.apply(rc.point)
            n_local = inv_now.rotate(rc.normal_out_of_pad)
            motion = np.zeros(2)
            obj_now = self._body_pose_or_none(rc.body)
            obj_prev = self._prev_poses.get(rc.body)
            if obj_now is not None and obj_prev is not None:
                material = obj_now.inv().apply(rc.point)  # the object's point now touching
                before = inv_prev.apply(obj_prev.apply(material))
                motion = (p_local - before)[:2]
            tf = None
            if rc.tangential_force is not None:
                tf = inv_now.rotate(rc.tangential_force)[:2]
            out.append(Contact(rc.body, p_local, n_local, max(0.0, rc.penetration),
                               max(0.0, rc.normal_force), motion, tf))
        return out

    def contact_patches(self, pad: str) -> list[ContactPatch]:
        """Per touching body, what it does to this pad (the tactile model's input)."""
        key = f"patches:{pad}"
        if key not in self._cache:
            self._cache[key] = self._make_patches(pad)
        return list(self._cache[key])

    def _make_patches(self, pad: str) -> list[ContactPatch]:
        by_body: dict[str, list[Contact]] = {}
        for c in self.contacts(pad):
            by_body.setdefault(c.body, []).append(c)
        pad_now = self.state().robot.pad_poses[pad]
        pad_prev = self._prev_poses.get(f"pad:{pad}", pad_now)
        out = []
        for body, cs in sorted(by_body.items()):
            forces = np.array([c.normal_force for c in cs])
            points = np.array([c.point for c in cs])
            total = float(forces.sum())
            weights = forces / total if total > 0 else np.full(len(cs), 1.0 / len(cs))
            centroid = weights @ points
            obj_now, obj_prev = self._body_pose_or_none(body), self._prev_poses.get(body)
            rel_now = pad_now.inv() * obj_now if obj_now is not None else None
            if rel_now is not None and obj_prev is not None:
                rel_prev = pad_prev.inv() * obj_prev
                before = rel_prev.apply(rel_now.inv().apply(centroid))
                motion = (centroid - before)[:2]
                turn = quat_mul(rel_now.q, quat_conj(rel_prev.q))  # in the pad frame
                twist = float(quat_to_rotvec(turn)[2])
            else:  # not a scene body (the robot): the contacts' own motion, no twist
                motion = weights @ np.array([c.tangential_motion for c in cs])
                twist = 0.0
            out.append(ContactPatch(body, total, centroid, motion, twist, points, rel_now))
        return out

    def tactile_reading(self) -> TactileReading:
        """Both pads' tactile images, markers and descriptors now (computed when read)."""
        return self.tactile.reading()

    def snapshot(self) -> Snapshot:
        py = {"step_count": self.step_count, "tick_count": self.tick_count,
              "pending": list(self._pending), "gripper_command": self.gripper_command,
              "prev_poses": dict(self._prev_poses), "tactile": self.tactile.get_state()}
        return Snapshot(self._engine_snapshot(), py)

    def restore(self, snapshot: Snapshot) -> None:
        self._engine_restore(snapshot.engine_state)
        self._invalidate()
        self.step_count = snapshot.python_state["step_count"]
        self.tick_count = snapshot.python_state["tick_count"]
        self._pending = list(snapshot.python_state["pending"])
        self.gripper_command = snapshot.python_state["gripper_command"]
        self._prev_poses = dict(snapshot.python_state["prev_poses"])
        self.tactile.set_state(snapshot.python_state["tactile"])

    # -------------------------------------------------------------- helpers
    def _body_pose_or_none(self, name: str) -> Pose | None:
        bodies = self.state().bodies
        if name in bodies:
            return bodies[name].pose
        return None

    def _remember_poses(self) -> None:
        s = self.state()
        self._prev_poses = {k: b.pose for k, b in s.bodies.items()}
        for pad, pose in s.robot.pad_poses.items():
            self._prev_poses[f"pad:{pad}"] = pose
