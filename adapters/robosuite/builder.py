"""The MJCF model: robosuite's Panda arm and Panda gripper composed with robosuite's model
classes (ManipulationTask, EmptyArena) once per adapter, brought to the common robot spec,
and each episode's scene added to it as bodies (robosuite separates models like this from
its environments; here the runtime is adapter.py).

The gripper gets one box gel pad per finger at the common place, 0.1 kg fingers without
robosuite's joint damping, armature and friction loss, and position actuators set to the
common servo (kp 2000 N/m, kv 40 N s/m, 70 N cap): a MuJoCo position actuator *is* that
servo. Friction follows MuJoCo's rule: a contact pair takes the larger of the two geoms'
frictions, so pads and table carry friction 0 and an object's own coefficient decides;
torsional friction is condim 4 with a torsion coefficient of mu x the torsion length.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from functools import lru_cache

from adapters.robosuite.settings import RobosuiteSettings
from harness.kernel import scene as sc
from harness.kernel.robot import (
    GRASP_IN_HAND,
    PAD_HALF_LENGTH,
    PAD_HALF_WIDTH,
    PAD_THICKNESS,
    GripperModel,
)

FINGER_BASE_Z = 0.0524  # robosuite's finger bodies sit this far down its gripper body
# The grasp frame in robosuite's gripper body: its left finger opens along -x of that body,
# so the harness frame (z approach, y to the left pad) is that body turned +90 deg about z.
GRASP_QUAT_WXYZ = "0.7071068 0 0 0.7071068"
VIEW_CAMERA = "harness_view"  # the one camera every rendered view is set on


def wxyz(q) -> str:
    return f"{q[3]:.9g} {q[0]:.9g} {q[1]:.9g} {q[2]:.9g}"


def vec(v) -> str:
    return " ".join(f"{float(x):.9g}" for x in v)


def _geom_xml(s: sc.Shape, friction: str, name: str, mass: float | None) -> ET.Element:
    g = s.geometry
    attrs = {"name": name, "pos": vec(s.local_pose.p), "quat": wxyz(s.local_pose.q),
             "rgba": vec(s.rgba), "friction": friction, "condim": "4"}
    if isinstance(g, sc.Box):
        attrs.update(type="box", size=vec(g.half_extents))
    elif isinstance(g, sc.Cylinder):
        attrs.update(type="cylinder", size=vec([g.radius, g.length / 2.0]))
    elif isinstance(g, sc.Capsule):
        attrs.update(type="capsule", size=vec([g.radius, g.length / 2.0]))
    elif isinstance(g, sc.Sphere):
        attrs.update(type="sphere", size=vec([g.radius]))
    elif isinstance(g, sc.Mesh):
        attrs.update(type="mesh", mesh=f"{name}_mesh")
    else:
        raise TypeError(f"unsupported geometry {g!r}")
    if mass is not None:
        attrs["mass"] = f"{mass:.9g}"
    return ET.Element("geom", attrs)


def quiet_robosuite_import() -> None:
    """robosuite logs warnings on import (no private macro file, optional robot packages
    not installed) once per worker, into every run's log; none concerns the models used
    here. Its logger keeps its level and handlers, so a filter drops what is below ERROR."""
    import logging

    logger = logging.getLogger("robosuite_logs")  # robosuite.utils.log_utils' name
    if not any(isinstance(f, _BelowError) for f in logger.filters):
        logger.addFilter(_BelowError())


class _BelowError:
    @staticmethod
    def filter(record) -> bool:
        import logging

        return record.levelno >= logging.ERROR


def compose_robot(engine: RobosuiteSettings, servo: GripperModel) -> str:
    """robosuite's Panda + Panda gripper on an empty arena, as MJCF text, with the gripper
    brought to the common spec and visual-only meshes dropped (compiling 63 meshes of 330k
    vertices per episode took 0.75 s; the collision meshes take 20 ms)."""
    quiet_robosuite_import()
    from robosuite.models.arenas import EmptyArena
    from robosuite.models.grippers import PandaGripper
    from robosuite.models.robots import Panda
    from robosuite.models.tasks import ManipulationTask

    robot, gripper = Panda(), PandaGripper()
    robot.add_gripper(gripper)
    robot.set_base_xpos([0.0, 0.0, 0.0])
    root = ET.fromstring(ManipulationTask(mujoco_arena=EmptyArena(), mujoco_robots=[robot],
                                          mujoco_objects=[]).get_xml())
    for parent in root.iter():
        for child in list(parent):
            if child.tag == "geom" and child.get("contype") == "0" and \
                    child.get("conaffinity") == "0":
                parent.remove(child)  # visual-only
            if child.tag == "light" or (child.tag == "geom" and child.get("name", "")
                                        .endswith("floor")):
                parent.remove(child)
    used = {g.get("mesh") for g in root.iter("geom")}
    for asset in root.iter("asset"):
        for item in list(asset):
            if item.tag == "mesh" and item.get("name") not in used:
                asset.remove(item)
    bodies = {b.get("name"): b for b in root.iter("body")}
    for side, sign in (("left", 1.0), ("right", -1.0)):
        finger = bodies[f"gripper0_{side}finger"]
        for child in list(finger):
            if child.tag in ("geom", "body"):
                finger.remove(child)  # robosuite's finger meshes and its small pads
            if child.tag == "inertial":
                child.set("mass", "0.1")
                child.set("diaginertia", "2e-5 2e-5 2e-5")
                child.set("pos", "0 0 0.02")
            if child.tag == "joint":
                child.set("damping", "0")
                child.set("armature", "0")
                child.set("frictionloss", "0")
        # robosuite's right finger opens along its own -y (joint range -0.04..0)
        ET.SubElement(finger, "geom", {
            "name": f"harness_pad_{side}", "type": "box",
            "size": vec([PAD_HALF_WIDTH, PAD_THICKNESS / 2.0, PAD_HALF_LENGTH]),
            "pos": vec([0.0, sign * PAD_THICKNESS / 2.0, GRASP_IN_HAND - FINGER_BASE_Z]),
            "friction": "0 0 0", "condim": "4", "contype": "1", "conaffinity": "1",
            "solref": f"{engine.pad_contact_timeconst:.9g} 1",
            "rgba": "0.2 0.2 0.2 1"})
    grip_body = bodies["gripper0_right_gripper"]
    # robosuite's hand has 0.05-0.09 kg m^2 of inertia (ten times a real hand's): with
    # the wrist's 12 N m it lagged a 0.05 rad yaw by 75% and then overshot it. These are
    # the hand inertia values of ManiSkill3's Panda.
    inertial = grip_body.find("inertial")
    inertial.attrib.pop("quat", None)
    inertial.set("pos", "0 0 0.03")
    inertial.set("mass", "0.73")
    inertial.set("diaginertia", "0.0025 0.001 0.0017")
    ET.SubElement(grip_body, "site", {"name": "harness_grasp",
                                      "pos": vec([0, 0, GRASP_IN_HAND]),
                                      "quat": GRASP_QUAT_WXYZ, "size": "0.002"})
    # The arm: robosuite's torque motors become joint position servos (implicit in
    # MuJoCo's implicitfast integrator, so stiff gains are stable) on gravity-
    # compensated links - the same kind of servo as the other engines' arm drives. No force
    # clamp: MuJoCo's implicit integration keeps kv's damping even when the clamp is
    # active, which made the clamped wrist ~6x slower than its 12 N m allow (the other
    # engines' drives have no such effect).
    for act in list(root.iter("motor")):
        if "joint" in act.get("joint", ""):
            act.tag = "position"
            for key in ("ctrlrange", "ctrllimited", "gear"):
                act.attrib.pop(key, None)
            act.set("kp", f"{engine.arm_kp:.9g}")
            act.set("kv", f"{engine.arm_kd:.9g}")
    for body in root.iter("body"):
        if body.get("name", "").startswith(("robot0_", "gripper0_")):
            body.set("gravcomp", "1")
    # robosuite gives the arm joints armature 5.0 down to 0.71 (for its OSC's sake): with
    # the wrist's 12 N m that is 15 rad/s^2, too slow to follow a 20 Hz delta_ee command
    # the way the other engines' Pandas do. 0.1 is MuJoCo Menagerie's Panda value.
    for joint in root.iter("joint"):
        if joint.get("name", "").startswith("robot0_joint"):
            joint.set("armature", "0.1")
    for act in root.iter("position"):
        if "finger_joint" in act.get("joint", ""):
            act.set("kp", f"{servo.stiffness:.9g}")
            act.set("kv", f"{servo.damping:.9g}")
            act.set("forcerange", f"{-servo.max_force:.9g} {servo.max_force:.9g}")
    option = root.find("option")
    if option is None:
        option = ET.SubElement(root, "option")
    option.set("timestep", f"{1.0 / engine.physics_hz:.9g}")
    option.set("iterations", str(int(engine.solver_iterations)))
    option.set("cone", "elliptic")
    option.set("impratio", f"{engine.impratio:.9g}")
    option.set("integrator", "implicitfast")
    # MuJoCo's friction is soft: a held object creeps out of a grasp that holds it with
    # margin to spare (seen: 2 cm in 0.25 s at 8x the needed grip). The noslip solver
    # pass removes that creep, as in MuJoCo's own grasping advice.
    option.set("noslip_iterations", str(int(engine.noslip_iterations)))
    flag = option.find("flag")
    if flag is None:
        flag = ET.SubElement(option, "flag")
    flag.set("filterparent", "enable")  # a link never collides with its parent
    # Several contact points per convex pair: with one, a can lying on the table sank
    # 5.7 mm into it and grasped objects were squeezed out of the pads.
    flag.set("multiccd", "enable")
    visual = root.find("visual")
    if visual is None:
        visual = ET.SubElement(root, "visual")
    ET.SubElement(visual, "global", {"offwidth": "640", "offheight": "480"})
    return ET.tostring(root, encoding="unicode")


def _slot(tag: str) -> str:
    """Where a section's scene elements go in the robot's text: a comment, unique to it."""
    return f"<!--harness scene: {tag}-->"


@lru_cache(maxsize=4)
def _robot_text(template: str) -> str:
    """The template as every scene's model starts it, serialised once: a light and the view
    camera added, a contact section at the end if it has none, and a slot for the scene's
    elements at the end of its asset, worldbody and contact sections. Serialising the robot
    was most of the text's cost (3-4 ms a reset); the slots are filled by string, which
    gives exactly the text the whole tree would (tests/test_robosuite_scene.py)."""
    root = ET.fromstring(template)
    world = root.find("worldbody")
    ET.SubElement(world, "light", {"pos": "0.5 0 1.5", "dir": "0 0 -1",
                                   "directional": "true"})
    # A fixed camera whose pose each render sets: a free camera cannot roll, and the
    # wrist camera must turn with the hand as in the other engines.
    ET.SubElement(world, "camera", {"name": VIEW_CAMERA, "pos": "0 0 1", "fovy": "60"})
    if root.find("contact") is None:
        ET.SubElement(root, "contact")
    for tag in ("asset", "worldbody", "contact"):
        root.find(tag).append(ET.Comment(_slot(tag)[4:-3]))
    return ET.tostring(root, encoding="unicode")


class SceneModel:
    """The robot template plus one scene's bodies and articulations, as MJCF text."""

    def __init__(self, engine: RobosuiteSettings, torsion_length: float) -> None:
        self.engine, self.torsion_length = engine, torsion_length

    def friction(self, mu: float) -> str:
        torsion = mu * self.torsion_length * self.engine.torsion_scale
        return f"{mu:.9g} {torsion:.9g} 0.0001"

    def xml(self, template: str, scene: sc.Scene) -> str:
        """The template with the scene's bodies, articulations, their mesh assets and
        contact exclusions appended (each section's new elements after its own)."""
        world, assets, contact = (ET.Element(tag) for tag in ("worldbody", "asset", "contact"))
        for body in scene.bodies:
            world.append(self._body_xml(body, assets))
        for art in scene.articulations:
            world.append(self._articulation_xml(art, assets))
            # A static base is welded to the world, and MuJoCo filters no contacts with the
            # world: exclude each link's contacts with its parent explicitly (as the other
            # engines do for jointed neighbours).
            for link in art.links:
                parent = art.name if link.parent == "base" else f"{art.name}/{link.parent}"
                ET.SubElement(contact, "exclude", {"body1": parent,
                                                   "body2": f"{art.name}/{link.name}"})
        # The robot's text is made once per template; only the scene is serialised here.
        text = _robot_text(template)
        for section in (assets, world, contact):
            added = "".join(ET.tostring(el, encoding="unicode") for el in section)
            text = text.replace(_slot(section.tag), added, 1)
        return text.replace("<contact></contact>", "<contact />", 1)  # as the tree writes it

    @staticmethod
    def _mesh_assets(shapes, prefix: str, assets: ET.Element) -> None:
        for i, s in enumerate(shapes):
            if isinstance(s.geometry, sc.Mesh):
                ET.SubElement(assets, "mesh", {"name": f"{prefix}_g{i}_mesh",
                                               "file": s.geometry.path,
                                               "scale": vec(s.geometry.scale)})

    def _body_xml(self, body: sc.Body, assets: ET.Element) -> ET.Element:
        el = ET.Element("body", {"name": body.name, "pos": vec(body.pose.p),
                                 "quat": wxyz(body.pose.q)})
        if not body.static:
            ET.SubElement(el, "freejoint", {"name": f"{body.name}__free"})
        self._mesh_assets(body.shapes, body.name, assets)
        total = sum(sc.volume(s.geometry) for s in body.shapes)
        # A table carries friction 0: the object's coefficient then decides the pair.
        mu = 0.0 if body.static and body.name == "table" else body.friction
        for i, s in enumerate(body.shapes):
            mass = body.mass * sc.volume(s.geometry) / total if not body.static else None
            el.append(_geom_xml(s, self.friction(mu), f"{body.name}_g{i}", mass))
        return el

    def _articulation_xml(self, art: sc.Articulation, assets: ET.Element) -> ET.Element:
        base = ET.Element("body", {"name": art.name, "pos": vec(art.pose.p),
                                   "quat": wxyz(art.pose.q)})
        if art.base_mass > 0:
            ET.SubElement(base, "freejoint", {"name": f"{art.name}__free"})
        self._mesh_assets(art.base_shapes, art.name, assets)
        for i, s in enumerate(art.base_shapes):
            base.append(_geom_xml(s, self.friction(art.friction), f"{art.name}_g{i}",
                                  art.base_mass / len(art.base_shapes) if art.base_mass else None))
        elements = {"base": base}
        for link in art.links:
            key = f"{art.name}/{link.name}"
            el = ET.SubElement(elements[link.parent], "body", {
                "name": key, "pos": vec(link.joint_pose.p), "quat": wxyz(link.joint_pose.q)})
            ET.SubElement(el, "inertial", {"pos": vec(sc.centre_of_mass(link.shapes)),
                                           "mass": f"{link.mass:.9g}",
                                           "diaginertia": "1e-4 1e-4 1e-4"})
            ET.SubElement(el, "joint", {
                "name": key, "type": "hinge" if link.joint_type == "revolute" else "slide",
                "axis": vec(link.axis), "limited": "true", "range": vec(link.limits),
                "frictionloss": f"{link.friction:.9g}", "damping": f"{link.damping:.9g}",
                # MuJoCo friction loss is a soft constraint that creeps under a steady load;
                # the stiffest reference (2 timesteps) keeps it near stiction.
                "solreffriction": f"{2.0 / self.engine.physics_hz:.9g} 1"})
            self._mesh_assets(link.shapes, key, assets)
            for i, s in enumerate(link.shapes):
                el.append(_geom_xml(s, self.friction(link.contact_friction), f"{key}_g{i}",
                                    None))
            elements[link.name] = el
        return base
