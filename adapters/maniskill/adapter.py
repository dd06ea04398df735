"""SAPIEN 3 / ManiSkill3 adapter (`sim=maniskill`): CPU PhysX, ManiSkill3's Panda.

The robot is ManiSkill3's own Panda (its `panda_v2.urdf` asset) made tactile like every
adapter's (adapters/panda_model.py); the engine is SAPIEN 3's CPU PhysX, driven directly
rather than through ManiSkill3's BaseEnv. Why not the env layer: it rebuilds the robot and
its controllers on every reconfigure, works in batched torch tensors that one CPU env does
not need, and its 3.0.1 `pd_ee_delta_pose` turns rotation commands the wrong way (ManiSkill
issue #1469). The arm control law here is the one every adapter uses (differential IK from
the measured state, stiff joint drives), so the engines differ in physics only.

PhysX facts handled here: contact impulses are normal only (tangential motion comes from
poses in adapters/base.py; tangential force is None); it averages the two materials'
friction where PyBullet multiplies them, so materials are set so that a pad (1.0) against
an object of friction mu gives mu, as in every engine; torsional friction is PhysX's patch
radius on the pads; snapshot/restore is `pack`/`unpack`, close but not bit-exact.
SAPIEN needs a Vulkan device even to build a scene with visuals: CPU Mesa lavapipe >= 24
(scripts/install-vulkan.sh).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from adapters.base import (
    ARM_LOWER,
    ARM_REST,
    ARM_UPPER,
    AdapterConfig,
    RawContact,
    SimAdapter,
    dls_joint_step,
    pad_pose_from_ee,
)
from adapters.panda_model import tactile_panda_urdf
from harness.geometry import Pose, quat_to_matrix, rotation_delta
from harness.scene import (
    Articulation,
    Body,
    Box,
    Capsule,
    Cylinder,
    Mesh,
    Scene,
    Shape,
    Sphere,
    volume,
)
from harness.types import CAMERAS, BodyState, RobotState, SimState

ARM_EFFORT = np.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0])
FINGERS = ("panda_leftfinger", "panda_rightfinger")
ROBOT_GROUP_BIT = 1 << 30
PAD_OF = {"panda_leftfinger": "left", "panda_rightfinger": "right"}

DEFAULT_ENGINE = {
    "physics_hz": 240.0,
    "solver_position_iterations": 30,
    "solver_velocity_iterations": 4,
    "arm_stiffness": 4.0e4,  # N m/rad: stiff enough to track like a position servo
    "arm_damping": 400.0,  # ~critical for the Panda links: c/k = 10 ms, well inside 50 ms
    "pad_friction": 1.0,
    "table_friction": 1.0,
    "contact_offset": 0.002,  # m: PhysX's default 2 cm reports far-away pairs as contacts
}

# SAPIEN/PhysX quaternions are (w, x, y, z); the harness's are (x, y, z, w).


def _wxyz(q: np.ndarray) -> list[float]:
    return [float(q[3]), float(q[0]), float(q[1]), float(q[2])]


def _xyzw(q) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    return np.array([q[1], q[2], q[3], q[0]])


def _sapien_pose(pose: Pose):
    import sapien

    return sapien.Pose(pose.p.tolist(), _wxyz(pose.q))


def _pose(sp) -> Pose:
    return Pose(np.asarray(sp.p, dtype=float), _xyzw(sp.q))


# PhysX cylinders and capsules run along local x; the scene's along local z.
_Z_TO_X = Pose.from_euler([0, 0, 0], [0.0, -np.pi / 2, 0.0])


def maniskill_panda_urdf() -> str:
    import mani_skill

    src = Path(mani_skill.__file__).parent / "assets" / "robots" / "panda" / "panda_v2.urdf"
    return tactile_panda_urdf(src, "franka_description/meshes/", "sapien", grasp_link=True)


class ManiSkillAdapter(SimAdapter):
    name = "maniskill"

    def __init__(self, config: AdapterConfig | None = None) -> None:
        super().__init__(config)
        unknown = set(self.config.engine) - set(DEFAULT_ENGINE)
        if unknown:
            raise ValueError(f"unknown maniskill engine settings {sorted(unknown)}; "
                             f"valid: {sorted(DEFAULT_ENGINE)}")
        self.engine = {**DEFAULT_ENGINE, **self.config.engine}
        self.substeps = int(round(self.engine["physics_hz"] / self.config.control_hz))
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
        self._cameras: dict[tuple, Any] = {}

    # ------------------------------------------------------------------ build
    def _build(self, scene: Scene) -> None:
        sapien = self._sapien
        px = sapien.physx.PhysxCpuSystem()
        self.scene = sapien.Scene([px, sapien.render.RenderSystem(self._device)])
        self.scene.set_timestep(1.0 / self.engine["physics_hz"])
        self.scene.set_ambient_light([0.5, 0.5, 0.5])
        self.scene.add_directional_light([0.3, 0.5, -1.0], [0.8, 0.8, 0.8])
        self._cameras = {}
        loader = self.scene.create_urdf_loader()
        loader.fix_root_link = True
        self.robot = loader.load(self._urdf)
        self.robot.set_root_pose(sapien.Pose())
        self.robot.set_solver_position_iterations(self.engine["solver_position_iterations"])
        self.robot.set_solver_velocity_iterations(self.engine["solver_velocity_iterations"])
        self.links = {link.name: link for link in self.robot.get_links()}
        self.joints = self.robot.get_active_joints()
        for link in self.links.values():
            link.disable_gravity = True  # the drives are gravity-compensated, as a Panda's are
            for shape in link.collision_shapes:  # no self-collision (as in PyBullet's default):
                groups = shape.get_collision_groups()  # shapes sharing a bit in group 2
                groups[2] |= ROBOT_GROUP_BIT  # never collide with each other
                shape.set_collision_groups(groups)
        for j, effort in zip(self.joints[:7], ARM_EFFORT):
            j.set_drive_properties(self.engine["arm_stiffness"], self.engine["arm_damping"],
                                   float(effort))
        for j in self.joints[7:]:
            j.set_drive_properties(0.0, 0.0)  # fingers: the common servo, as joint forces
        pad_mat = self._material(self.engine["pad_friction"], pad=True)
        for name in FINGERS:
            for shape in self.links[name].collision_shapes:
                shape.set_physical_material(pad_mat)
                shape.set_patch_radius(self.config.pad_torsion_length)
                shape.set_min_patch_radius(self.config.pad_torsion_length)
                shape.set_contact_offset(self.engine["contact_offset"])
        self.pm = self.robot.create_pinocchio_model()
        self._grasp_index = self.robot.get_links().index(self.links["harness_grasp"])
        self._bodies: dict[str, Any] = {}
        self._art_links: dict[str, Any] = {}
        self._names: dict[Any, str] = {}
        for body in scene.bodies:
            self._bodies[body.name] = self._make_body(body)
        for art in scene.articulations:
            self._make_articulation(art)
        self._head = scene.head_camera
        self._set_robot(ARM_REST, self.gripper_command)

    def _material(self, friction: float, pad: bool = False):
        """PhysX averages the pair's coefficients; PyBullet multiplies them. With pads and
        table at 1.0, an object material of 2 mu - 1 makes both pairs come out at mu (for
        mu >= 0.5; below that the pair is at least 0.5, a stated limit of this port)."""
        f = friction if pad else max(0.0, 2.0 * friction - self.engine["pad_friction"])
        return self._sapien.physx.PhysxMaterial(f, f, 0.0)

    def _add_shapes(self, builder, shapes: tuple[Shape, ...], material, density: float) -> None:
        render = self._sapien.render
        for s in shapes:
            g, local = s.geometry, s.local_pose
            colour = render.RenderMaterial(base_color=list(s.rgba))
            if isinstance(g, (Cylinder, Capsule)):
                local = local * _Z_TO_X
            sp = _sapien_pose(local)
            if isinstance(g, Box):
                builder.add_box_collision(sp, list(g.half_extents), material, density)
                builder.add_box_visual(sp, list(g.half_extents), colour)
            elif isinstance(g, Cylinder):
                builder.add_cylinder_collision(sp, g.radius, g.length / 2.0, material, density)
                builder.add_cylinder_visual(sp, g.radius, g.length / 2.0, colour)
            elif isinstance(g, Capsule):
                builder.add_capsule_collision(sp, g.radius, g.length / 2.0, material, density)
                builder.add_capsule_visual(sp, g.radius, g.length / 2.0, colour)
            elif isinstance(g, Sphere):
                builder.add_sphere_collision(sp, g.radius, material, density)
                builder.add_sphere_visual(sp, g.radius, colour)
            elif isinstance(g, Mesh):
                builder.add_convex_collision_from_file(g.path, sp, list(g.scale), material,
                                                       density)
                builder.add_visual_from_file(g.path, sp, list(g.scale))
            else:
                raise TypeError(f"unsupported geometry {g!r}")

    def _make_body(self, body: Body):
        builder = self.scene.create_actor_builder()
        total = sum(volume(s.geometry) for s in body.shapes)
        density = body.mass / total if body.mass > 0 else 1000.0
        friction = self.engine["table_friction"] if body.name == "table" else body.friction
        mat = self._material(friction, pad=body.name == "table")
        self._add_shapes(builder, body.shapes, mat, density)
        builder.set_initial_pose(_sapien_pose(body.pose))
        entity = builder.build_static(body.name) if body.static else builder.build(body.name)
        self._names[entity.name] = body.name
        self._set_contact_offset(entity)
        return entity

    def _set_contact_offset(self, entity) -> None:
        for comp in entity.components:
            for shape in getattr(comp, "collision_shapes", []):
                shape.set_contact_offset(self.engine["contact_offset"])

    def _make_articulation(self, art: Articulation) -> None:
        ab = self.scene.create_articulation_builder()
        root = ab.create_link_builder()
        root.set_name(art.name)
        mat = self._material(art.friction)
        total = sum(volume(s.geometry) for s in art.base_shapes)
        self._add_shapes(root, art.base_shapes, mat,
                         art.base_mass / total if art.base_mass > 0 else 1000.0)
        builders = {"base": root}
        for link in art.links:
            lb = ab.create_link_builder(builders[link.parent])
            lb.set_name(f"{art.name}/{link.name}")
            lb.set_joint_name(link.name)
            vol = sum(volume(s.geometry) for s in link.shapes)
            self._add_shapes(lb, link.shapes, self._material(link.contact_friction),
                             link.mass / vol)
            # PhysX joints move along / about the joint frame's x: turn x onto the axis.
            axis = np.asarray(link.axis, dtype=float) / np.linalg.norm(link.axis)
            turn = _align_x(axis)
            lb.set_joint_properties("revolute" if link.joint_type == "revolute" else "prismatic",
                                    limits=[list(link.limits)],
                                    pose_in_parent=_sapien_pose(link.joint_pose * turn),
                                    pose_in_child=_sapien_pose(turn),
                                    friction=link.friction, damping=link.damping)
            builders[link.name] = lb
        ab.set_initial_pose(_sapien_pose(art.pose))
        arti = ab.build(fix_root_link=art.base_mass == 0.0)
        arti.set_name(art.name)
        for joint, link in zip(arti.get_active_joints(), art.links):
            joint.set_friction(link.friction)  # build() ignores it (seen in SAPIEN 3.0.3)
            joint.set_drive_properties(0.0, link.damping)
        self._bodies[art.name] = arti.get_links()[0]
        self._names[art.name] = art.name
        for lk in arti.get_links()[1:]:
            self._art_links[lk.name] = (arti, lk)
            self._names[lk.name] = lk.name
        for lk in arti.get_links():
            for shape in lk.collision_shapes:
                shape.set_contact_offset(self.engine["contact_offset"])

    # ------------------------------------------------------------------ robot
    def _set_robot(self, arm_q: np.ndarray, opening: float) -> None:
        q = np.concatenate([arm_q, [opening, opening]])
        self.robot.set_qpos(q.astype(np.float32))
        self.robot.set_qvel(np.zeros(9, dtype=np.float32))
        for j, qj in zip(self.joints[:7], arm_q):
            j.set_drive_target(float(qj))
        self._invalidate()

    def _jacobian(self, q9: np.ndarray) -> np.ndarray:
        """World-aligned Jacobian of the grasp point: pinocchio's body-frame Jacobian of the
        harness_grasp link, rotated into the world."""
        jac = np.asarray(self.pm.compute_single_link_local_jacobian(q9, self._grasp_index))
        self.pm.compute_forward_kinematics(q9)
        r = quat_to_matrix(_xyzw(self.pm.get_link_pose(self._grasp_index).q))
        return np.vstack([r @ jac[:3, :7], r @ jac[3:, :7]])

    def _fk(self, q9: np.ndarray) -> Pose:
        self.pm.compute_forward_kinematics(q9)
        return _pose(self.pm.get_link_pose(self._grasp_index))

    def ik(self, ee_pose: Pose) -> np.ndarray:
        q = ARM_REST.copy()
        for _ in range(100):
            q9 = np.concatenate([q, [0.0, 0.0]])
            ee = self._fk(q9)
            err = np.concatenate([ee_pose.p - ee.p, rotation_delta(ee.q, ee_pose.q)])
            if np.linalg.norm(err) < 1e-7:
                break
            q = np.clip(q + dls_joint_step(self._jacobian(q9), err, q), ARM_LOWER, ARM_UPPER)
        return q

    def _drive(self, ee_target: Pose) -> None:
        q9 = np.asarray(self.robot.get_qpos(), dtype=float)
        ee = self._fk(q9)
        err = np.concatenate([ee_target.p - ee.p, rotation_delta(ee.q, ee_target.q)])
        q_target = np.clip(q9[:7] + dls_joint_step(self._jacobian(q9), err, q9[:7]),
                           ARM_LOWER, ARM_UPPER)
        for j, qj in zip(self.joints[:7], q_target):
            j.set_drive_target(float(qj))
        servo = self.config.gripper
        qf = np.zeros(9, dtype=np.float32)
        for _ in range(self.substeps):
            q, qd = self.robot.get_qpos(), self.robot.get_qvel()
            qf[7] = servo.force(self.gripper_command, float(q[7]), float(qd[7]))
            qf[8] = servo.force(self.gripper_command, float(q[8]), float(qd[8]))
            self.robot.set_qf(qf)
            self.scene.step()
        self._invalidate()

    def engine_step(self) -> None:
        for _ in range(self.substeps):
            self.scene.step()
        self._invalidate()

    # ------------------------------------------------------------------ state
    def _read_state(self) -> SimState:
        q = np.asarray(self.robot.get_qpos(), dtype=float)
        hand = _pose(self.links["panda_hand"].entity_pose)
        ee = _pose(self.links["harness_grasp"].entity_pose)
        del hand
        pads = {"left": pad_pose_from_ee(ee, float(q[7]), "left"),
                "right": pad_pose_from_ee(ee, float(q[8]), "right")}
        robot = RobotState(q[:7].copy(), ee, float(0.5 * (q[7] + q[8])),
                           float(self.gripper_command), pads)
        bodies: dict[str, BodyState] = {}
        for name, ent in self._bodies.items():
            comp = _rigid(ent)
            lin = np.asarray(getattr(comp, "linear_velocity", np.zeros(3)), dtype=float)
            ang = np.asarray(getattr(comp, "angular_velocity", np.zeros(3)), dtype=float)
            bodies[name] = BodyState(_pose(getattr(ent, "entity_pose", None) or ent.pose),
                                     lin, ang)
        joints: dict[str, float] = {}
        for key, (arti, lk) in self._art_links.items():
            idx = arti.get_links().index(lk) - 1
            joints[key] = float(np.asarray(arti.get_qpos())[idx])
            bodies[key] = BodyState(_pose(lk.entity_pose), np.asarray(lk.linear_velocity),
                                    np.asarray(lk.angular_velocity))
        return SimState(self.step_count, robot, bodies, joints)

    def set_body_pose(self, name: str, pose: Pose) -> None:
        if name not in self._bodies:
            raise KeyError(f"unknown body {name!r}; valid: {sorted(self._bodies)}")
        ent = self._bodies[name]
        ent.set_pose(_sapien_pose(pose))
        comp = _rigid(ent)
        if hasattr(comp, "set_linear_velocity"):
            comp.set_linear_velocity([0.0, 0.0, 0.0])
            comp.set_angular_velocity([0.0, 0.0, 0.0])
        self._invalidate()
        self._remember_poses()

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
            body = self._names.get(other, "robot")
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
        targets = [j.get_drive_target() for j in self.joints[:7]]
        return (self.scene.physx_system.pack(), targets)

    def _engine_restore(self, state: Any) -> None:
        data, targets = state
        self.scene.physx_system.unpack(data)
        for j, t in zip(self.joints[:7], targets):
            j.set_drive_target(t)
        self._invalidate()

    # ------------------------------------------------------------------ cameras
    def render(self, camera: str, width: int, height: int) -> np.ndarray:
        if camera not in CAMERAS:
            raise ValueError(f"unknown camera {camera!r}; valid: {list(CAMERAS)}")
        if camera == "head":
            h = self._head
            eye, target, up, fov = (np.array(h.eye), np.array(h.target), np.array(h.up),
                                    h.fov_deg)
        else:
            ee = self.state().robot.ee_pose
            eye, target = ee.apply([0.08, 0.0, -0.10]), ee.apply([0.0, 0.0, 0.08])
            up, fov = -ee.axis(0), 75.0
        key = (width, height, fov)
        if key not in self._cameras:
            self._cameras[key] = self.scene.add_camera(f"cam{len(self._cameras)}", width,
                                                       height, np.deg2rad(fov), 0.01, 5.0)
        cam = self._cameras[key]
        cam.entity.set_pose(_sapien_pose(_look_at(eye, target, up)))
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


def _align_x(axis: np.ndarray) -> Pose:
    """A rotation taking the x axis onto `axis`."""
    x = np.array([1.0, 0.0, 0.0])
    cross = np.cross(x, axis)
    s, c = np.linalg.norm(cross), float(axis @ x)
    if s < 1e-9:
        return Pose() if c > 0 else Pose.from_euler([0, 0, 0], [0.0, 0.0, np.pi])
    from harness.geometry import quat_from_rotvec

    return Pose([0, 0, 0], quat_from_rotvec(cross / s * np.arctan2(s, c)))


def _look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray) -> Pose:
    """SAPIEN cameras look along their x with z up (y to the left)."""
    from scipy.spatial.transform import Rotation

    fwd = (target - eye) / np.linalg.norm(target - eye)
    left = np.cross(up, fwd)
    left /= np.linalg.norm(left)
    up2 = np.cross(fwd, left)
    return Pose(eye, Rotation.from_matrix(np.column_stack([fwd, left, up2])).as_quat())
