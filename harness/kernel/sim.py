"""The simulator contract and its shared controller: one small synchronous interface that
the harness alone depends on, implemented once.

An adapter knows physics and nothing about tasks or methods: it implements the engine hooks
(harness.kernel.engine_hooks) and inherits `SimAdapter`, which implements the contract
as template methods over them, so the adapters agree by construction:

- the ``delta_ee`` action rule: translation and a world-frame rotation vector added to the
  *measured* end-effector pose (no target wind-up), gripper as an absolute opening, spread
  over the realism profile's ticks with its latency;
- the arm-control law (harness.kernel.robot): one damped-least-squares step per control
  period, and a reset IK solved to a stated tolerance; an engine supplies the kinematics
  and the actuation;
- tangential motion of an object relative to a pad, from poses by finite differences
  (never from an engine's reported velocities), and the per-body contact patches;
- the cameras' views (head from the scene, wrist from the grasp frame);
- engine settings: a dataclass per adapter, unknown keys refused by name;
- snapshots that include the Python-side state (pending commands, the pad sensor's state).

The pads' tactile sensor is injected (`PadSensor`): the adapter integrates it every engine
tick and keeps its state in snapshots, without knowing the tactile model.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, fields, replace
from typing import Any, Protocol

import numpy as np

from harness.kernel.engine_hooks import EngineHooks, Snapshot
from harness.kernel.geometry import (
    Pose,
    apply_delta_rotation,
    quat_conj,
    quat_mul,
    quat_to_rotvec,
)
from harness.kernel.robot import (
    GripperModel,
    arm_step_towards,
    reset_ik,
    validate_action,
)
from harness.kernel.scene import Scene
from harness.kernel.types import (
    CAMERAS,
    GRIPPER_MAX,
    PADS,
    Contact,
    ContactPatch,
    RobotState,
    SimState,
)

# Where the wrist camera sits in the grasp frame, what it looks at, and its field of view.
WRIST_EYE = (0.08, 0.0, -0.10)
WRIST_TARGET = (0.0, 0.0, 0.08)
WRIST_FOV_DEG = 75.0


@dataclass(frozen=True)
class Actuation:
    """How a policy action reaches the engine (the realism profile sets it; the default is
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
    actuation: Actuation = field(default_factory=Actuation)
    # The adapter's engine settings (solver iterations, contact softness, ...) by name; the
    # adapter's settings dataclass gives the defaults and refuses unknown keys.
    engine: dict[str, Any] = field(default_factory=dict)


@dataclass
class StepClock:
    """Where an adapter's time goes while it is being timed (see SimAdapter.timed): its
    control steps, the wall time inside them, and the part of that inside the engine's own
    physics substeps. Both rates come from the same steps, so their ratio is the adapter's
    overhead over its engine on exactly the physics it ran."""

    steps: int = 0
    step_seconds: float = 0.0
    engine_seconds: float = 0.0


class PadSensor(Protocol):
    """What the adapter needs of the pads' sensor (the tactile model implements it)."""

    def reset(self, scene: Scene) -> None: ...
    def integrate(self, tick: int, patches: dict[str, list[ContactPatch]]) -> None: ...
    def get_state(self) -> Any: ...
    def set_state(self, state: Any) -> None: ...
    def reading(self) -> Any: ...
    # noise_stream: extra key of the image and marker noise (see SimAdapter.noise_stream)
    noise_stream: tuple[int, ...]


class SimAdapter(EngineHooks):
    """The shared controller every simulator adapter inherits: the simulator contract the
    harness uses, implemented once over the engine hooks (harness.kernel.engine_hooks)."""

    def __init__(self, config: AdapterConfig | None = None,
                 sensor: PadSensor | None = None) -> None:
        self.config = config or AdapterConfig()
        self.engine = self._engine_settings(self.config.engine)
        self.substeps = int(round(getattr(self.engine, "physics_hz", self.config.control_hz)
                                  / self.config.control_hz))
        self.sensor = sensor
        self.step_count = 0
        self.tick_count = 0  # engine control periods (= step_count on the ideal robot)
        # for the cost of training: control steps and restores over the simulator's life
        self.steps_simulated = 0
        self.restores_done = 0
        self.gripper_command = GRIPPER_MAX
        # An extra key of every seeded noise stream (proprioceptive, tactile image, marker):
        # () is the streams runs have always had; a repeated branch from a restored state
        # draws fresh noise under another key (see noise()). Not part of a snapshot.
        self.noise_stream: tuple[int, ...] = ()
        self._scene: Scene | None = None
        self._prev_poses: dict[str, Pose] = {}
        # Readings of the current engine state (state, contacts): tasks, safety checks and
        # observations all read them every step. Anything that changes the engine state
        # must call _invalidate().
        self._cache: dict[str, Any] = {}
        self._pending: list[tuple[np.ndarray, float | None]] = []  # delayed tick commands
        self.clock: StepClock | None = None  # set while timed() is active

    def _engine_settings(self, given: dict[str, Any]) -> Any:
        if self.settings is None:
            if given:
                raise ValueError(f"{self.name} takes no engine settings, got {sorted(given)}")
            return None
        valid = [f.name for f in fields(self.settings)]
        unknown = sorted(set(given) - set(valid))
        if unknown:
            raise ValueError(f"unknown {self.name} engine settings {unknown}; valid: "
                             f"{sorted(valid)}")
        return self.settings(**given)

    def _invalidate(self) -> None:
        self._cache.clear()

    # -------------------------------------------------------------- arm control
    def ik(self, ee_pose: Pose) -> np.ndarray:
        """Arm joint positions that put the grasp frame at ee_pose within IK_TOLERANCE, the
        ones closest to the rest posture (robot.reset_ik; only for resets: the engine's
        state is untouched afterwards). IKError if the pose cannot be reached."""
        with self._kinematics() as at:
            q, _ = reset_ik(at, ee_pose)
        self._invalidate()
        return q

    def _drive(self, ee_target: Pose) -> None:
        """One control period towards ee_target: a DLS step from the measured state."""
        q, ee, jac = self._arm_now()
        self._actuate(q, arm_step_towards(ee_target, ee, jac, q))
        self._invalidate()

    def _substep(self) -> None:
        """One physics substep, its time counted while the adapter is timed."""
        if self.clock is None:
            self._physics_step()
            return
        t0 = time.perf_counter()
        self._physics_step()
        self.clock.engine_seconds += time.perf_counter() - t0

    @contextmanager
    def timed(self) -> Iterator[StepClock]:
        """Within the block, the control steps and their engine time are counted (for
        benchmarks: the harness's share of an episode, the adapter's over its engine)."""
        self.clock = StepClock()
        try:
            yield self.clock
        finally:
            self.clock = None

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
        if self.sensor is not None:
            self.sensor.reset(scene)

    def reset_robot(self, ee_pose: Pose, opening: float = GRIPPER_MAX) -> None:
        opening = float(np.clip(opening, 0.0, GRIPPER_MAX))
        self._set_robot(self.ik(ee_pose), opening)
        self.gripper_command = opening
        self._remember_poses()

    def set_body_pose(self, name: str, pose: Pose) -> None:
        """Teleport a dynamic body (zero velocity), e.g. during a scripted reset."""
        self._place_body(name, pose)
        self._invalidate()
        self._remember_poses()

    def step(self, action) -> None:
        """Execute one delta_ee action: one control period on the ideal robot; with a
        realism profile, spread over ticks_per_action engine periods, each command
        running latency_ticks periods late."""
        t0 = time.perf_counter() if self.clock is not None else 0.0
        a = validate_action(action)
        act = self.config.actuation
        piece = a[:6] / act.ticks_per_action
        self._pending.extend([(piece, float(a[6]))] * act.ticks_per_action)
        self.step_count += 1
        self.steps_simulated += 1  # never restored: what training cost (jobs.simulated)
        for _ in range(act.ticks_per_action):
            delta, gripper = self._pending.pop(0)
            self._tick(delta, gripper)
        if self.clock is not None:
            self.clock.steps += 1
            self.clock.step_seconds += time.perf_counter() - t0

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
        if self.sensor is not None:
            self.sensor.integrate(self.tick_count,
                                  {pad: self.contact_patches(pad) for pad in PADS})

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
        noise = np.random.default_rng([self.step_count, 7, *self.noise_stream]).normal(
            0.0, std, 3)
        return replace(robot, ee_pose=Pose(robot.ee_pose.p + noise, robot.ee_pose.q))

    @contextmanager
    def noise(self, stream: int) -> Iterator[None]:
        """Within the block, the sensor and proprioceptive noise come from stream `stream`
        (0: the usual streams), so the same restored state can be repeated under fresh
        noise; the usual streams come back after it."""
        if not isinstance(stream, int) or stream < 0:
            raise ValueError(f"noise stream must be an integer >= 0, got {stream!r}")
        key = () if stream == 0 else (stream,)
        saved = self.noise_stream
        self._set_noise_stream(key)
        try:
            yield
        finally:
            self._set_noise_stream(saved)

    def _set_noise_stream(self, key: tuple[int, ...]) -> None:
        self.noise_stream = key
        if self.sensor is not None:
            self.sensor.noise_stream = key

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
        obj_inv: dict[str, Pose] = {}  # per touching body: a pad has several contacts
        for rc in self._raw_contacts(pad):
            p_local = inv_now.apply(rc.point)
            n_local = inv_now.rotate(rc.normal_out_of_pad)
            motion = np.zeros(2)
            obj_now = self._body_pose_or_none(rc.body)
            obj_prev = self._prev_poses.get(rc.body)
            if obj_now is not None and obj_prev is not None:
                if rc.body not in obj_inv:
                    obj_inv[rc.body] = obj_now.inv()
                material = obj_inv[rc.body].apply(rc.point)  # the object's point now touching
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

    def tactile_reading(self) -> Any:
        """Both pads' tactile images, markers and descriptors now (computed when read)."""
        if self.sensor is None:
            raise RuntimeError(f"this {self.name} adapter was built without a pad sensor")
        return self.sensor.reading()

    def camera_view(self, camera: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """(eye, target, up, fov in degrees) of the 'head' or 'wrist' camera now."""
        if camera not in CAMERAS:
            raise ValueError(f"unknown camera {camera!r}; valid: {list(CAMERAS)}")
        if camera == "head":
            if self._scene is None:
                raise RuntimeError("no scene is loaded")
            h = self._scene.head_camera
            return np.array(h.eye), np.array(h.target), np.array(h.up), h.fov_deg
        ee = self.state().robot.ee_pose
        return (ee.apply(WRIST_EYE), ee.apply(WRIST_TARGET), -ee.axis(0), WRIST_FOV_DEG)

    def render(self, camera: str, width: int, height: int) -> np.ndarray:
        """RGB uint8 (height, width, 3) from the 'head' or 'wrist' camera."""
        eye, target, up, fov = self.camera_view(camera)
        return self._render_view(eye, target, up, fov, width, height)

    def snapshot(self) -> Snapshot:
        py = {"step_count": self.step_count, "tick_count": self.tick_count,
              "pending": list(self._pending), "gripper_command": self.gripper_command,
              "prev_poses": dict(self._prev_poses),
              "sensor": self.sensor.get_state() if self.sensor is not None else None}
        return Snapshot(self._engine_snapshot(), py)

    def restore(self, snapshot: Snapshot) -> None:
        self.restores_done += 1
        self._engine_restore(snapshot.engine_state)
        self._invalidate()
        self.step_count = snapshot.python_state["step_count"]
        self.tick_count = snapshot.python_state["tick_count"]
        self._pending = list(snapshot.python_state["pending"])
        self.gripper_command = snapshot.python_state["gripper_command"]
        self._prev_poses = dict(snapshot.python_state["prev_poses"])
        if self.sensor is not None:
            self.sensor.set_state(snapshot.python_state["sensor"])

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


__all__ = ["Actuation", "AdapterConfig", "PadSensor", "SimAdapter", "StepClock"]
