"""Building a scene in SAPIEN 3: the tactile Panda (ManiSkill3's own `panda_v2.urdf` made
tactile by adapters/panda_model.py) and the scene description's actors and articulations.

PhysX rules handled here: it averages the two materials' friction where PyBullet multiplies
them, so materials are set so that a pad (1.0) against an object of friction mu gives mu;
torsional friction is PhysX's patch radius on the pads; its cylinders and capsules run along
local x (the scene's along z); its joints move along the joint frame's x.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from adapters.maniskill.settings import ManiSkillSettings
from adapters.panda_model import tactile_panda_urdf
from harness.kernel import scene as sc
from harness.kernel.geometry import Pose, quat_from_rotvec
from harness.kernel.robot import ARM_EFFORT

FINGERS = ("panda_leftfinger", "panda_rightfinger")
ROBOT_GROUP_BIT = 1 << 30

# SAPIEN/PhysX quaternions are (w, x, y, z); the harness's are (x, y, z, w).


def wxyz(q: np.ndarray) -> list[float]:
    return [float(q[3]), float(q[0]), float(q[1]), float(q[2])]


def xyzw(q) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    return np.array([q[1], q[2], q[3], q[0]])


def sapien_pose(pose: Pose):
    import sapien

    return sapien.Pose(pose.p.tolist(), wxyz(pose.q))


def to_pose(sp) -> Pose:
    return Pose(np.asarray(sp.p, dtype=float), xyzw(sp.q))


# PhysX cylinders and capsules run along local x; the scene's along local z.
_Z_TO_X = Pose.from_euler([0, 0, 0], [0.0, -np.pi / 2, 0.0])


def maniskill_panda_urdf() -> str:
    import mani_skill

    src = Path(mani_skill.__file__).parent / "assets" / "robots" / "panda" / "panda_v2.urdf"
    return tactile_panda_urdf(src, "franka_description/meshes/", "sapien", grasp_link=True)


def align_x(axis: np.ndarray) -> Pose:
    """A rotation taking the x axis onto `axis`."""
    x = np.array([1.0, 0.0, 0.0])
    cross = np.cross(x, axis)
    s, c = np.linalg.norm(cross), float(axis @ x)
    if s < 1e-9:
        return Pose() if c > 0 else Pose.from_euler([0, 0, 0], [0.0, 0.0, np.pi])
    return Pose([0, 0, 0], quat_from_rotvec(cross / s * np.arctan2(s, c)))


@dataclass
class Built:
    """Handles of a built scene, by scene name."""

    robot: Any
    links: dict[str, Any]  # the robot's links by name
    joints: list  # the robot's active joints (7 arm, 2 fingers)
    bodies: dict[str, Any] = field(default_factory=dict)  # scene name -> entity / root link
    art_links: dict[str, tuple[Any, Any]] = field(default_factory=dict)  # key -> (arti, link)
    names: dict[str, str] = field(default_factory=dict)  # engine entity name -> scene name


class SapienBuilder:
    """Builds one scene into a fresh SAPIEN scene with the engine settings."""

    def __init__(self, scene, engine: ManiSkillSettings, torsion_length: float) -> None:
        import sapien

        self._sapien = sapien
        self.scene, self.engine, self.torsion_length = scene, engine, torsion_length

    def robot(self, urdf: str, parsed: dict) -> Built:
        """The robot, built into this scene from the URDF (parsed once: `parsed` keeps the
        articulation builder between scenes; parsing was half of a scene's build)."""
        if "robot" not in parsed:
            loader = self.scene.create_urdf_loader()
            loader.fix_root_link = True
            articulations, actors, cameras = loader.parse(urdf)
            if len(articulations) != 1 or actors or cameras:
                raise RuntimeError(f"{urdf}: expected one articulation and nothing else")
            parsed["robot"] = articulations[0]
        builder = parsed["robot"]
        builder.set_scene(self.scene)
        robot = builder.build()
        robot.set_root_pose(self._sapien.Pose())
        robot.set_solver_position_iterations(self.engine.solver_position_iterations)
        robot.set_solver_velocity_iterations(self.engine.solver_velocity_iterations)
        links = {link.name: link for link in robot.get_links()}
        joints = robot.get_active_joints()
        for link in links.values():
            link.disable_gravity = True  # the drives are gravity-compensated, as a Panda's are
            for shape in link.collision_shapes:  # no self-collision (as in PyBullet's default):
                groups = shape.get_collision_groups()  # shapes sharing a bit in group 2
                groups[2] |= ROBOT_GROUP_BIT  # never collide with each other
                shape.set_collision_groups(groups)
        for j, effort in zip(joints[:7], ARM_EFFORT):
            j.set_drive_properties(self.engine.arm_stiffness, self.engine.arm_damping,
                                   float(effort))
        for j in joints[7:]:
            j.set_drive_properties(0.0, 0.0)  # fingers: the common servo, as joint forces
        pad_mat = self.material(self.engine.pad_friction, pad=True)
        for name in FINGERS:
            for shape in links[name].collision_shapes:
                shape.set_physical_material(pad_mat)
                shape.set_patch_radius(self.torsion_length)
                shape.set_min_patch_radius(self.torsion_length)
                shape.set_contact_offset(self.engine.contact_offset)
        return Built(robot, links, joints)

    def contents(self, built: Built, scene: sc.Scene) -> None:
        for body in scene.bodies:
            built.bodies[body.name] = self.body(built, body)
        for art in scene.articulations:
            self.articulation(built, art)

    def material(self, friction: float, pad: bool = False):
        """PhysX averages the pair's coefficients; PyBullet multiplies them. With pads and
        table at 1.0, an object material of 2 mu - 1 makes both pairs come out at mu (for
        mu >= 0.5; below that the pair is at least 0.5, a stated limit of this port)."""
        f = friction if pad else max(0.0, 2.0 * friction - self.engine.pad_friction)
        return self._sapien.physx.PhysxMaterial(f, f, 0.0)

    def add_shapes(self, builder, shapes: tuple[sc.Shape, ...], material, density: float) -> None:
        render = self._sapien.render
        for s in shapes:
            g, local = s.geometry, s.local_pose
            colour = render.RenderMaterial(base_color=list(s.rgba))
            if isinstance(g, (sc.Cylinder, sc.Capsule)):
                local = local * _Z_TO_X
            sp = sapien_pose(local)
            if isinstance(g, sc.Box):
                builder.add_box_collision(sp, list(g.half_extents), material, density)
                builder.add_box_visual(sp, list(g.half_extents), colour)
            elif isinstance(g, sc.Cylinder):
                builder.add_cylinder_collision(sp, g.radius, g.length / 2.0, material, density)
                builder.add_cylinder_visual(sp, g.radius, g.length / 2.0, colour)
            elif isinstance(g, sc.Capsule):
                builder.add_capsule_collision(sp, g.radius, g.length / 2.0, material, density)
                builder.add_capsule_visual(sp, g.radius, g.length / 2.0, colour)
            elif isinstance(g, sc.Sphere):
                builder.add_sphere_collision(sp, g.radius, material, density)
                builder.add_sphere_visual(sp, g.radius, colour)
            elif isinstance(g, sc.Mesh):
                builder.add_convex_collision_from_file(g.path, sp, list(g.scale), material,
                                                       density)
                builder.add_visual_from_file(g.path, sp, list(g.scale))
            else:
                raise TypeError(f"unsupported geometry {g!r}")

    def body(self, built: Built, body: sc.Body):
        builder = self.scene.create_actor_builder()
        total = sum(sc.volume(s.geometry) for s in body.shapes)
        density = body.mass / total if body.mass > 0 else 1000.0
        friction = self.engine.table_friction if body.name == "table" else body.friction
        mat = self.material(friction, pad=body.name == "table")
        self.add_shapes(builder, body.shapes, mat, density)
        builder.set_initial_pose(sapien_pose(body.pose))
        entity = builder.build_static(body.name) if body.static else builder.build(body.name)
        built.names[entity.name] = body.name
        for comp in entity.components:
            for shape in getattr(comp, "collision_shapes", []):
                shape.set_contact_offset(self.engine.contact_offset)
        return entity

    def articulation(self, built: Built, art: sc.Articulation) -> None:
        ab = self.scene.create_articulation_builder()
        root = ab.create_link_builder()
        root.set_name(art.name)
        mat = self.material(art.friction)
        total = sum(sc.volume(s.geometry) for s in art.base_shapes)
        self.add_shapes(root, art.base_shapes, mat,
                        art.base_mass / total if art.base_mass > 0 else 1000.0)
        builders = {"base": root}
        for link in art.links:
            lb = ab.create_link_builder(builders[link.parent])
            lb.set_name(f"{art.name}/{link.name}")
            lb.set_joint_name(link.name)
            vol = sum(sc.volume(s.geometry) for s in link.shapes)
            self.add_shapes(lb, link.shapes, self.material(link.contact_friction),
                            link.mass / vol)
            # PhysX joints move along / about the joint frame's x: turn x onto the axis.
            axis = np.asarray(link.axis, dtype=float) / np.linalg.norm(link.axis)
            turn = align_x(axis)
            lb.set_joint_properties("revolute" if link.joint_type == "revolute" else "prismatic",
                                    limits=[list(link.limits)],
                                    pose_in_parent=sapien_pose(link.joint_pose * turn),
                                    pose_in_child=sapien_pose(turn),
                                    friction=link.friction, damping=link.damping)
            builders[link.name] = lb
        ab.set_initial_pose(sapien_pose(art.pose))
        arti = ab.build(fix_root_link=art.base_mass == 0.0)
        arti.set_name(art.name)
        for joint, link in zip(arti.get_active_joints(), art.links):
            joint.set_friction(link.friction)  # build() ignores it (seen in SAPIEN 3.0.3)
            joint.set_drive_properties(0.0, link.damping)
        built.bodies[art.name] = arti.get_links()[0]
        built.names[art.name] = art.name
        for lk in arti.get_links()[1:]:
            built.art_links[lk.name] = (arti, lk)
            built.names[lk.name] = lk.name
        for lk in arti.get_links():
            for shape in lk.collision_shapes:
                shape.set_contact_offset(self.engine.contact_offset)
