"""SAPIEN 3 / ManiSkill3 adapter runtime (`sim=maniskill`): the engine hooks of the contract.

The engine is SAPIEN 3's CPU PhysX, driven directly rather than through ManiSkill3's BaseEnv
(README.md beside this file says why); the arm runs the control law every adapter uses
(a DLS step from the measured state, stiff joint drives), so the engines differ in physics
only. PhysX reports normal contact impulses only (tangential motion comes from poses in the
contract; tangential force is None); snapshot/restore is `pack`/`unpack`, close but not
bit-exact. SAPIEN needs a Vulkan device even to build a scene with visuals: CPU Mesa
lavapipe >= 24 (scripts/install-vulkan.sh).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from adapters.maniskill.builder import (
    FINGERS,
    Built,
    SapienBuilder,
    maniskill_panda_urdf,
    sapien_pose,
    to_pose,
    xyzw,
)
from adapters.maniskill.settings import ManiSkillSettings
from harness.kernel.engine_hooks import Kinematics, RawContact
from harness.kernel.geometry import Pose, quat_to_matrix
from harness.kernel.robot import ARM_REST, pad_pose_from_ee
from harness.kernel.scene import Scene
from harness.kernel.sim import AdapterConfig, PadSensor, SimAdapter
from harness.kernel.types import BodyState, RobotState, SimState


class ManiSkillAdapter(SimAdapter):
    name = "maniskill"
    settings = ManiSkillSettings

    def __init__(self, config: AdapterConfig | None = None,
                 sensor: PadSensor | None = None) -> None:
        super().__init__(config, sensor)
        import sapien

        self._sapien = sapien
        try:
            self._device = sapien.Device("cpu")
            sapien.render.RenderSystem(self._device)
        except Exception as exc:  # no Vulkan: say how to get it rather than a C++ trace
            raise RuntimeError(
                "sim=maniskill needs a Vulkan device; on a machine without a GPU install "
                "Mesa's lavapipe >= 24 with scripts/install-vulkan.sh") from exc
        self._urdf = maniskill_panda_urdf()
        self.scene = None
        self.pm = None  # pinocchio model of the robot (stateless: every call passes q)
        self._parsed: dict = {}  # the robot's parsed URDF, built into every new scene
        self._cameras: dict[tuple, Any] = {}

    # ------------------------------------------------------------------ build
    def _build(self, scene: Scene) -> None:
        sapien = self._sapien
        px = sapien.physx.PhysxCpuSystem()
        self.scene = sapien.Scene([px, sapien.render.RenderSystem(self._device)])
        self.scene.set_timestep(1.0 / self.engine.physics_hz)
        self.scene.set_ambient_light([0.5, 0.5, 0.5])
        self.scene.add_directional_light([0.3, 0.5, -1.0], [0.8, 0.8, 0.8])
        self._cameras = {}
        build = SapienBuilder(self.scene, self.engine, self.config.pad_torsion_length)
        self._built: Built = build.robot(self._urdf, self._parsed)
        self.robot = self._built.robot
        if self.pm is None:  # the same robot every scene: its kinematic model once
            self.pm = self.robot.create_pinocchio_model()
        self._grasp_index = self.robot.get_links().index(self._built.links["harness_grasp"])
        build.contents(self._built, scene)
        self._set_robot(ARM_REST, self.gripper_command)

    # ------------------------------------------------------------------ robot
    def _set_robot(self, arm_q: np.ndarray, opening: float) -> None:
        q = np.concatenate([arm_q, [opening, opening]])
        self.robot.set_qpos(q.astype(np.float32))
        self.robot.set_qvel(np.zeros(9, dtype=np.float32))
        for j, qj in zip(self._built.joints[:7], arm_q):
            j.set_drive_target(float(qj))
        self._invalidate()

    def _jacobian(self, q9: np.ndarray) -> np.ndarray:
        """World-aligned Jacobian of the grasp point: pinocchio's body-frame Jacobian of the
        harness_grasp link, rotated into the world."""
        jac = np.asarray(self.pm.compute_single_link_local_jacobian(q9, self._grasp_index))
        self.pm.compute_forward_kinematics(q9)
        r = quat_to_matrix(xyzw(self.pm.get_link_pose(self._grasp_index).q))
        return np.vstack([r @ jac[:3, :7], r @ jac[3:, :7]])

    def _fk(self, q9: np.ndarray) -> Pose:
        self.pm.compute_forward_kinematics(q9)
        return to_pose(self.pm.get_link_pose(self._grasp_index))

    @contextmanager
    def _kinematics(self) -> Iterator[Kinematics]:
        """Pinocchio's model, fingers closed: the engine is never touched."""
        def at(q: np.ndarray):
            q9 = np.concatenate([q, [0.0, 0.0]])
            return self._fk(q9), lambda: self._jacobian(q9)

        yield at

    def _arm_now(self) -> tuple[np.ndarray, Pose, np.ndarray]:
        q9 = np.asarray(self.robot.get_qpos(), dtype=float)
        return q9[:7], self._fk(q9), self._jacobian(q9)

    def _actuate(self, q_now: np.ndarray, q_target: np.ndarray) -> None:
        for j, qj in zip(self._built.joints[:7], q_target):
            j.set_drive_target(float(qj))
        servo = self.config.gripper
        qf = np.zeros(9, dtype=np.float32)
        for _ in range(self.substeps):
            q, qd = self.robot.get_qpos(), self.robot.get_qvel()
            qf[7] = servo.force(self.gripper_command, float(q[7]), float(qd[7]))
            qf[8] = servo.force(self.gripper_command, float(q[8]), float(qd[8]))
            self.robot.set_qf(qf)
            self._substep()

    def _physics_step(self) -> None:
        self.scene.step()

    # ------------------------------------------------------------------ state
    def _read_state(self) -> SimState:
        q = np.asarray(self.robot.get_qpos(), dtype=float)
        ee = to_pose(self._built.links["harness_grasp"].entity_pose)
        pads = {"left": pad_pose_from_ee(ee, float(q[7]), "left"),
                "right": pad_pose_from_ee(ee, float(q[8]), "right")}
        robot = RobotState(q[:7].copy(), ee, float(0.5 * (q[7] + q[8])),
                           float(self.gripper_command), pads)
        bodies: dict[str, BodyState] = {}
        for name, ent in self._built.bodies.items():
            comp = _rigid(ent)
            lin = np.asarray(getattr(comp, "linear_velocity", np.zeros(3)), dtype=float)
            ang = np.asarray(getattr(comp, "angular_velocity", np.zeros(3)), dtype=float)
            bodies[name] = BodyState(to_pose(getattr(ent, "entity_pose", None) or ent.pose),
                                     lin, ang)
        joints: dict[str, float] = {}
        for key, (arti, lk) in self._built.art_links.items():
            idx = arti.get_links().index(lk) - 1
            joints[key] = float(np.asarray(arti.get_qpos())[idx])
            bodies[key] = BodyState(to_pose(lk.entity_pose), np.asarray(lk.linear_velocity),
                                    np.asarray(lk.angular_velocity))
        return SimState(self.step_count, robot, bodies, joints)

    def _place_body(self, name: str, pose: Pose) -> None:
        bodies = self._built.bodies
        if name not in bodies:
            raise KeyError(f"unknown body {name!r}; valid: {sorted(bodies)}")
        ent = bodies[name]
        ent.set_pose(sapien_pose(pose))
        comp = _rigid(ent)
        if hasattr(comp, "set_linear_velocity"):
            comp.set_linear_velocity([0.0, 0.0, 0.0])
            comp.set_angular_velocity([0.0, 0.0, 0.0])

    def _raw_contacts(self, pad: str) -> list[RawContact]:
        finger = FINGERS[0] if pad == "left" else FINGERS[1]
        dt = self.scene.get_timestep()
        out = []
        for c in self.scene.get_contacts():
            names = [b.entity.name for b in c.bodies]
            if finger not in names:
                continue
            k = names.index(finger)
            other = names[1 - k]
            body = self._built.names.get(other, "robot")
            for pt in c.points:
                if pt.separation > 5e-4 and not np.any(pt.impulse):
                    continue  # inside the contact offset but not touching
                # The normal points the way bodies[0] must move to separate; impulse is on it.
                n = np.asarray(pt.normal, dtype=float)
                normal_out = -n if k == 0 else n
                force = float(np.linalg.norm(pt.impulse)) / dt
                out.append(RawContact(body, np.asarray(pt.position, dtype=float), normal_out,
                                      -float(pt.separation), force, None))
        return out

    # ------------------------------------------------------------------ snapshot
    def _engine_snapshot(self) -> Any:
        targets = [j.get_drive_target() for j in self._built.joints[:7]]
        return (self.scene.physx_system.pack(), targets)

    def _engine_restore(self, state: Any) -> None:
        data, targets = state
        self.scene.physx_system.unpack(data)
        for j, t in zip(self._built.joints[:7], targets):
            j.set_drive_target(t)

    # ------------------------------------------------------------------ cameras
    def _render_view(self, eye, target, up, fov_deg, width, height) -> np.ndarray:
        key = (width, height, fov_deg)
        if key not in self._cameras:
            self._cameras[key] = self.scene.add_camera(f"cam{len(self._cameras)}", width,
                                                       height, np.deg2rad(fov_deg), 0.01, 5.0)
        cam = self._cameras[key]
        cam.entity.set_pose(sapien_pose(_look_at(eye, target, up)))
        self.scene.update_render()
        cam.take_picture()
        rgba = np.asarray(cam.get_picture("Color"))
        return (np.clip(rgba[..., :3], 0.0, 1.0) * 255).astype(np.uint8)

    def close(self) -> None:
        self.scene = None


def _rigid(entity):
    """The rigid-body component of an actor entity (or the link itself)."""
    comps = getattr(entity, "components", None)
    if comps is None:
        return entity
    for comp in comps:
        if hasattr(comp, "collision_shapes"):
            return comp
    return entity


def _look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray) -> Pose:
    """SAPIEN cameras look along their x with z up (y to the left)."""
    fwd = (target - eye) / np.linalg.norm(target - eye)
    left = np.cross(up, fwd)
    left /= np.linalg.norm(left)
    up2 = np.cross(fwd, left)
    return Pose(eye, Rotation.from_matrix(np.column_stack([fwd, left, up2])).as_quat())
