"""robosuite 1.5 / MuJoCo adapter (`sim=robosuite`): robosuite's Panda, MuJoCo physics.

The model is robosuite's own Panda arm and Panda gripper, composed with robosuite's model
classes (ManipulationTask, EmptyArena) once per adapter; each episode adds the scene's
bodies as MJCF and compiles a fresh MjModel, so an episode never depends on the one before.
The gripper is brought to the common specification (adapters/base.py): one box gel pad
per finger at the common place, 0.1 kg fingers without robosuite's joint damping, armature
and friction loss, and its position actuators set to the common servo (kp 2000 N/m, kv
40 N s/m, 70 N cap) - a MuJoCo position actuator *is* that servo.

The arm runs the control law every adapter uses (differential IK from the measured state,
then a stiff joint PD with MuJoCo's own gravity and Coriolis compensation), not robosuite's
OSC controller: see benchmarks/run.py and the README for the measured cost of robosuite's
controller and why it is not used. So there is no robosuite controller state to save;
snapshot/restore is MuJoCo's full integration state (mj_getState), which is exact.

MuJoCo facts handled here: a contact pair takes the larger of the two geoms' frictions, so
pads and table carry friction 0 and an object's own coefficient decides; torsional
friction is condim 4 with a torsion coefficient of mu x the common torsion length.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import Any

import numpy as np

from adapters.base import (
    ARM_LOWER,
    ARM_REST,
    ARM_UPPER,
    GRASP_IN_HAND,
    PAD_HALF_LENGTH,
    PAD_HALF_WIDTH,
    PAD_THICKNESS,
    AdapterConfig,
    RawContact,
    SimAdapter,
    dls_joint_step,
    pad_pose_from_ee,
)
from harness.geometry import Pose, quat_to_matrix, rotation_delta
from harness.scene import Articulation, Body, Box, Capsule, Cylinder, Mesh, Scene, Shape, Sphere
from harness.types import CAMERAS, BodyState, RobotState, SimState

DEFAULT_ENGINE = {
    "physics_hz": 500.0,  # robosuite's 2 ms step
    "arm_kp": 4.0e4,  # N m/rad: the joint servos settle within a 50 ms control step
    "arm_kd": 500.0,
    "solver_iterations": 50,
    "noslip_iterations": 5,
    # MuJoCo's default contacts (20 ms) are far softer than the other engines': a can turned
    # in the hand rolled and slid out of the pads (expert 66/100 on lift_can). 4 ms, two
    # time steps, is the stiffest stable value (expert ~81% on 16 seeds).
    "pad_contact_timeconst": 0.004,
    "setpoint_ramp": 0.5,  # fraction of the control period over which the arm set-point ramps
    "impratio": 1.0,  # MuJoCo's default; 10 recovered only 2 of 14 failed lift_can seeds
    # MuJoCo's torsional friction is a soft constraint that creeps under a steady torque: a
    # can turned upright in the hand kept pivoting about the pad normal (lift_can expert
    # 86/100, 11 of its 14 failures at the horizon, nearly upright). Twice the common
    # torsion length gives 96/100 (three times: 100/100 but the reference falls to 11/100).
    "torsion_scale": 2.0,
}
ARM_EFFORT = np.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0])
FINGER_BASE_Z = 0.0524  # robosuite's finger bodies sit this far down its gripper body
# The grasp frame in robosuite's gripper body: its left finger opens along -x of that body,
# so the harness frame (z approach, y to the left pad) is that body turned +90 deg about z.
GRASP_QUAT_WXYZ = "0.7071068 0 0 0.7071068"


def _wxyz(q: np.ndarray) -> str:
    return f"{q[3]:.9g} {q[0]:.9g} {q[1]:.9g} {q[2]:.9g}"


def _vec(v) -> str:
    return " ".join(f"{float(x):.9g}" for x in v)


def _geom_xml(s: Shape, friction: str, name: str, mass: float | None) -> ET.Element:
    g = s.geometry
    attrs = {"name": name, "pos": _vec(s.local_pose.p), "quat": _wxyz(s.local_pose.q),
             "rgba": _vec(s.rgba), "friction": friction, "condim": "4"}
    if isinstance(g, Box):
        attrs.update(type="box", size=_vec(g.half_extents))
    elif isinstance(g, Cylinder):
        attrs.update(type="cylinder", size=_vec([g.radius, g.length / 2.0]))
    elif isinstance(g, Capsule):
        attrs.update(type="capsule", size=_vec([g.radius, g.length / 2.0]))
    elif isinstance(g, Sphere):
        attrs.update(type="sphere", size=_vec([g.radius]))
    elif isinstance(g, Mesh):
        attrs.update(type="mesh", mesh=f"{name}_mesh")
    else:
        raise TypeError(f"unsupported geometry {g!r}")
    if mass is not None:
        attrs["mass"] = f"{mass:.9g}"
    return ET.Element("geom", attrs)


class RobosuiteAdapter(SimAdapter):
    name = "robosuite"

    def __init__(self, config: AdapterConfig | None = None) -> None:
        super().__init__(config)
        unknown = set(self.config.engine) - set(DEFAULT_ENGINE)
        if unknown:
            raise ValueError(f"unknown robosuite engine settings {sorted(unknown)}; "
                             f"valid: {sorted(DEFAULT_ENGINE)}")
        self.engine = {**DEFAULT_ENGINE, **self.config.engine}
        self.substeps = int(round(self.engine["physics_hz"] / self.config.control_hz))
        import mujoco

        self._mj = mujoco
        self._template = self._compose_robot()
        self.model = self.data = None
        self._renderers: dict[tuple[int, int], Any] = {}

    # ------------------------------------------------------------------ model
    def _compose_robot(self) -> str:
        """robosuite's Panda + Panda gripper on an empty arena, as MJCF text, with the
        gripper brought to the common spec and visual-only meshes dropped (compiling 63
        meshes of 330k vertices per episode took 0.75 s; the collision meshes take 20 ms)."""
        import logging

        logging.getLogger("robosuite").setLevel(logging.ERROR)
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
                "size": _vec([PAD_HALF_WIDTH, PAD_THICKNESS / 2.0, PAD_HALF_LENGTH]),
                "pos": _vec([0.0, sign * PAD_THICKNESS / 2.0, GRASP_IN_HAND - FINGER_BASE_Z]),
                "friction": "0 0 0", "condim": "4", "contype": "1", "conaffinity": "1",
                "solref": f"{self.engine['pad_contact_timeconst']:.9g} 1",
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
                                          "pos": _vec([0, 0, GRASP_IN_HAND]),
                                          "quat": GRASP_QUAT_WXYZ, "size": "0.002"})
        # The arm: robosuite's torque motors become joint position servos (implicit in
        # MuJoCo's implicitfast integrator, so stiff gains are stable) on gravity-
        # compensated links - the same kind of servo as the other engines' arm drives.
        for act in list(root.iter("motor")):
            if "joint" in act.get("joint", ""):
                act.tag = "position"
                effort = act.get("ctrlrange", "-87 87").split()[1]
                for key in ("ctrlrange", "ctrllimited", "gear"):
                    act.attrib.pop(key, None)
                act.set("kp", f"{self.engine['arm_kp']:.9g}")
                act.set("kv", f"{self.engine['arm_kd']:.9g}")
                # No force clamp: MuJoCo's implicit integration keeps kv's damping even
                # when the clamp is active, which made the clamped wrist ~6x slower than
                # its 12 N m allow (the other engines' drives have no such effect).
                del effort
        for body in root.iter("body"):
            if body.get("name", "").startswith(("robot0_", "gripper0_")):
                body.set("gravcomp", "1")
        # robosuite gives the arm joints armature 5.0 down to 0.71 (for its OSC's sake): with
        # the wrist's 12 N m that is 15 rad/s^2, too slow to follow a 20 Hz delta_ee command
        # the way the other engines' Pandas do. 0.1 is MuJoCo Menagerie's Panda value.
        for joint in root.iter("joint"):
            if joint.get("name", "").startswith("robot0_joint"):
                joint.set("armature", "0.1")
        servo = self.config.gripper
        for act in root.iter("position"):
            if "finger_joint" in act.get("joint", ""):
                act.set("kp", f"{servo.stiffness:.9g}")
                act.set("kv", f"{servo.damping:.9g}")
                act.set("forcerange", f"{-servo.max_force:.9g} {servo.max_force:.9g}")
        option = root.find("option")
        if option is None:
            option = ET.SubElement(root, "option")
        option.set("timestep", f"{1.0 / self.engine['physics_hz']:.9g}")
        option.set("iterations", str(int(self.engine["solver_iterations"])))
        option.set("cone", "elliptic")
        option.set("impratio", f"{self.engine['impratio']:.9g}")
        option.set("integrator", "implicitfast")
        # MuJoCo's friction is soft: a held object creeps out of a grasp that holds it with
        # margin to spare (seen: 2 cm in 0.25 s at 8x the needed grip). The noslip solver
        # pass removes that creep, as in MuJoCo's own grasping advice.
        option.set("noslip_iterations", str(int(self.engine["noslip_iterations"])))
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

    def _build(self, scene: Scene) -> None:
        mj = self._mj
        root = ET.fromstring(self._template)
        world = root.find("worldbody")
        ET.SubElement(world, "light", {"pos": "0.5 0 1.5", "dir": "0 0 -1", "directional": "true"})
        assets = root.find("asset")
        for body in scene.bodies:
            world.append(self._body_xml(body, assets))
        contact = root.find("contact")
        if contact is None:
            contact = ET.SubElement(root, "contact")
        for art in scene.articulations:
            world.append(self._articulation_xml(art, assets))
            # A static base is welded to the world, and MuJoCo filters no contacts with the
            # world: exclude each link's contacts with its parent explicitly (as the other
            # engines do for jointed neighbours).
            for link in art.links:
                parent = art.name if link.parent == "base" else f"{art.name}/{link.parent}"
                ET.SubElement(contact, "exclude", {"body1": parent,
                                                   "body2": f"{art.name}/{link.name}"})
        self.model = mj.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
        self.data = mj.MjData(self.model)
        m = self.model
        self._arm_qpos = [m.joint(f"robot0_joint{i}").qposadr[0] for i in range(1, 8)]
        self._arm_dof = [m.joint(f"robot0_joint{i}").dofadr[0] for i in range(1, 8)]
        self._finger_qpos = [m.joint(f"gripper0_finger_joint{i}").qposadr[0] for i in (1, 2)]
        self._arm_act = [m.actuator(f"robot0_torq_j{i}").id for i in range(1, 8)]
        self._finger_act = [m.actuator(f"gripper0_gripper_finger_joint{i}").id
                            for i in (1, 2)]
        self._site = m.site("harness_grasp").id
        self._pad_geoms = {"left": m.geom("harness_pad_left").id,
                           "right": m.geom("harness_pad_right").id}
        self._body_ids = {b.name: m.body(b.name).id for b in scene.bodies}
        self._free = {b.name: m.joint(f"{b.name}__free").qposadr[0]
                      for b in scene.bodies if not b.static}
        self._links = {f"{a.name}/{lk.name}": (m.body(f"{a.name}/{lk.name}").id,
                                               m.joint(f"{a.name}/{lk.name}").qposadr[0])
                       for a in scene.articulations for lk in a.links}
        for a in scene.articulations:
            self._body_ids[a.name] = m.body(a.name).id
        self._geom_owner = {}
        for g in range(m.ngeom):
            name = m.body(m.geom_bodyid[g]).name
            self._geom_owner[g] = name if (name in self._body_ids or name in self._links) \
                else "robot"
        self._head = scene.head_camera
        self._q_target = ARM_REST.copy()
        self._set_robot(ARM_REST, self.gripper_command)

    def _friction(self, mu: float) -> str:
        torsion = mu * self.config.pad_torsion_length * self.engine["torsion_scale"]
        return f"{mu:.9g} {torsion:.9g} 0.0001"

    def _mesh_assets(self, shapes, prefix: str, assets: ET.Element) -> None:
        for i, s in enumerate(shapes):
            if isinstance(s.geometry, Mesh):
                ET.SubElement(assets, "mesh", {"name": f"{prefix}_g{i}_mesh",
                                               "file": s.geometry.path,
                                               "scale": _vec(s.geometry.scale)})

    def _body_xml(self, body: Body, assets: ET.Element) -> ET.Element:
        el = ET.Element("body", {"name": body.name, "pos": _vec(body.pose.p),
                                 "quat": _wxyz(body.pose.q)})
        if not body.static:
            ET.SubElement(el, "freejoint", {"name": f"{body.name}__free"})
        self._mesh_assets(body.shapes, body.name, assets)
        from harness.scene import volume

        total = sum(volume(s.geometry) for s in body.shapes)
        # A table carries friction 0: the object's coefficient then decides the pair.
        mu = 0.0 if body.static and body.name == "table" else body.friction
        for i, s in enumerate(body.shapes):
            mass = body.mass * volume(s.geometry) / total if not body.static else None
            el.append(_geom_xml(s, self._friction(mu), f"{body.name}_g{i}", mass))
        return el

    def _articulation_xml(self, art: Articulation, assets: ET.Element) -> ET.Element:
        base = ET.Element("body", {"name": art.name, "pos": _vec(art.pose.p),
                                   "quat": _wxyz(art.pose.q)})
        if art.base_mass > 0:
            ET.SubElement(base, "freejoint", {"name": f"{art.name}__free"})
        self._mesh_assets(art.base_shapes, art.name, assets)
        for i, s in enumerate(art.base_shapes):
            base.append(_geom_xml(s, self._friction(art.friction), f"{art.name}_g{i}",
                                  art.base_mass / len(art.base_shapes) if art.base_mass else None))
        elements = {"base": base}
        from harness.scene import centre_of_mass

        for link in art.links:
            key = f"{art.name}/{link.name}"
            el = ET.SubElement(elements[link.parent], "body", {
                "name": key, "pos": _vec(link.joint_pose.p), "quat": _wxyz(link.joint_pose.q)})
            ET.SubElement(el, "inertial", {"pos": _vec(centre_of_mass(link.shapes)),
                                           "mass": f"{link.mass:.9g}",
                                           "diaginertia": "1e-4 1e-4 1e-4"})
            ET.SubElement(el, "joint", {
                "name": key, "type": "hinge" if link.joint_type == "revolute" else "slide",
                "axis": _vec(link.axis), "limited": "true", "range": _vec(link.limits),
                "frictionloss": f"{link.friction:.9g}", "damping": f"{link.damping:.9g}",
                # MuJoCo friction loss is a soft constraint that creeps under a steady load;
                # the stiffest reference (2 timesteps) keeps it near stiction.
                "solreffriction": f"{2.0 / self.engine['physics_hz']:.9g} 1"})
            self._mesh_assets(link.shapes, key, assets)
            for i, s in enumerate(link.shapes):
                el.append(_geom_xml(s, self._friction(link.contact_friction), f"{key}_g{i}",
                                    None))
            elements[link.name] = el
        return base

    # ------------------------------------------------------------------ robot
    def _set_robot(self, arm_q: np.ndarray, opening: float) -> None:
        d = self.data
        d.qpos[self._arm_qpos] = arm_q
        d.qpos[self._finger_qpos] = [opening, -opening]
        d.qvel[:] = 0.0
        self._q_target = np.array(arm_q, dtype=float)
        self._mj.mj_forward(self.model, d)
        self._invalidate()

    def _site_pose(self) -> Pose:
        from scipy.spatial.transform import Rotation

        d = self.data
        return Pose(d.site_xpos[self._site].copy(),
                    Rotation.from_matrix(d.site_xmat[self._site].reshape(3, 3)).as_quat())

    def _jacobian(self) -> np.ndarray:
        jp, jr = np.zeros((3, self.model.nv)), np.zeros((3, self.model.nv))
        self._mj.mj_jacSite(self.model, self.data, jp, jr, self._site)
        return np.vstack([jp[:, self._arm_dof], jr[:, self._arm_dof]])

    def ik(self, ee_pose: Pose) -> np.ndarray:
        d, mj = self.data, self._mj
        saved = d.qpos.copy()
        q = ARM_REST.copy()
        for _ in range(100):
            d.qpos[self._arm_qpos] = q
            mj.mj_kinematics(self.model, d)
            mj.mj_comPos(self.model, d)
            ee = self._site_pose()
            err = np.concatenate([ee_pose.p - ee.p, rotation_delta(ee.q, ee_pose.q)])
            if np.linalg.norm(err) < 1e-7:
                break
            q = np.clip(q + dls_joint_step(self._jacobian(), err, q), ARM_LOWER, ARM_UPPER)
        d.qpos[:] = saved
        mj.mj_forward(self.model, d)
        self._invalidate()
        return q

    def _drive(self, ee_target: Pose) -> None:
        d, m, mj = self.data, self.model, self._mj
        q = d.qpos[self._arm_qpos].copy()
        ee = self._site_pose()
        err = np.concatenate([ee_target.p - ee.p, rotation_delta(ee.q, ee_target.q)])
        self._q_target = np.clip(q + dls_joint_step(self._jacobian(), err, q),
                                 ARM_LOWER, ARM_UPPER)
        d.ctrl[self._finger_act] = [self.gripper_command, -self.gripper_command]
        # The servo set-point ramps to the target over half the period instead of jumping:
        # a jump makes these stiff servos accelerate the hand at ~100 m/s^2 for a few ms,
        # which shook held objects loose (a block slid 1.9 cm in a 5 cm lift at 8x the
        # grip it needs; with the ramp, 1 mm).
        ramp = max(1, int(self.engine["setpoint_ramp"] * self.substeps))
        for k in range(self.substeps):
            d.ctrl[self._arm_act] = q + (self._q_target - q) * min(1.0, (k + 1) / ramp)
            mj.mj_step(m, d)
        # mj_step leaves poses, Jacobians and contacts as they were *before* its last
        # integration; recompute them so every reading (and the next command) is current.
        mj.mj_forward(m, d)
        self._invalidate()

    def engine_step(self) -> None:
        for _ in range(self.substeps):
            self._mj.mj_step(self.model, self.data)
        self._invalidate()

    # ------------------------------------------------------------------ state
    def _read_state(self) -> SimState:
        from scipy.spatial.transform import Rotation

        d = self.data
        ee = self._site_pose()
        q1, q2 = float(d.qpos[self._finger_qpos[0]]), float(-d.qpos[self._finger_qpos[1]])
        pads = {"left": pad_pose_from_ee(ee, q1, "left"),
                "right": pad_pose_from_ee(ee, q2, "right")}
        robot = RobotState(d.qpos[self._arm_qpos].copy(), ee, 0.5 * (q1 + q2),
                           float(self.gripper_command), pads)
        bodies: dict[str, BodyState] = {}
        vel = np.zeros(6)
        for name, bid in list(self._body_ids.items()) + [(k, v[0]) for k, v in
                                                         self._links.items()]:
            self._mj.mj_objectVelocity(self.model, d, self._mj.mjtObj.mjOBJ_BODY, bid, vel, 0)
            pose = Pose(d.xpos[bid].copy(),
                        Rotation.from_matrix(d.xmat[bid].reshape(3, 3)).as_quat())
            bodies[name] = BodyState(pose, vel[3:].copy(), vel[:3].copy())
        joints = {k: float(d.qpos[adr]) for k, (_, adr) in self._links.items()}
        return SimState(self.step_count, robot, bodies, joints)

    def set_body_pose(self, name: str, pose: Pose) -> None:
        if name not in self._free:
            raise KeyError(f"unknown dynamic body {name!r}; valid: {sorted(self._free)}")
        adr = self._free[name]
        self.data.qpos[adr:adr + 7] = np.concatenate([pose.p, [pose.q[3], *pose.q[:3]]])
        dof = self.model.joint(f"{name}__free").dofadr[0]
        self.data.qvel[dof:dof + 6] = 0.0
        self._mj.mj_forward(self.model, self.data)
        self._invalidate()
        self._remember_poses()

    def _raw_contacts(self, pad: str) -> list[RawContact]:
        m, d, mj = self.model, self.data, self._mj
        pad_geom = self._pad_geoms[pad]
        out = []
        f6 = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            if pad_geom not in (c.geom1, c.geom2):
                continue
            other = c.geom2 if c.geom1 == pad_geom else c.geom1
            mj.mj_contactForce(m, d, i, f6)
            frame = c.frame.reshape(3, 3)  # rows: normal (geom1 -> geom2), two tangents
            # mj_contactForce is the force of geom1 on geom2 in the contact frame.
            sign = 1.0 if c.geom1 == pad_geom else -1.0  # on the object, by the pad
            normal_out = sign * frame[0]
            tangential = sign * (f6[1] * frame[1] + f6[2] * frame[2])
            out.append(RawContact(self._geom_owner[other], c.pos.copy(), normal_out,
                                  max(0.0, -float(c.dist)), float(f6[0]), tangential))
        return out

    # ------------------------------------------------------------------ snapshot
    def _engine_snapshot(self) -> Any:
        mj = self._mj
        spec = mj.mjtState.mjSTATE_INTEGRATION
        state = np.zeros(mj.mj_stateSize(self.model, spec))
        mj.mj_getState(self.model, self.data, state, spec)
        return state, self._q_target.copy()

    def _engine_restore(self, state: Any) -> None:
        mj = self._mj
        values, q_target = state
        mj.mj_setState(self.model, self.data, values, mj.mjtState.mjSTATE_INTEGRATION)
        mj.mj_forward(self.model, self.data)
        self._q_target = q_target.copy()
        self._invalidate()

    # ------------------------------------------------------------------ cameras
    def render(self, camera: str, width: int, height: int) -> np.ndarray:
        if camera not in CAMERAS:
            raise ValueError(f"unknown camera {camera!r}; valid: {list(CAMERAS)}")
        mj = self._mj
        if camera == "head":
            h = self._head
            eye, target, up, fov = np.array(h.eye), np.array(h.target), np.array(h.up), h.fov_deg
        else:
            ee = self.state().robot.ee_pose
            eye, target = ee.apply([0.08, 0.0, -0.10]), ee.apply([0.0, 0.0, 0.08])
            up, fov = -ee.axis(0), 75.0
        key = (width, height)
        if key not in self._renderers or self._renderers[key][1] is not self.model:
            self._renderers[key] = (mj.Renderer(self.model, height, width), self.model)
        renderer = self._renderers[key][0]
        cam = mj.MjvCamera()
        cam.type = mj.mjtCamera.mjCAMERA_FREE
        fwd = (target - eye) / np.linalg.norm(target - eye)
        cam.lookat[:] = target
        cam.distance = float(np.linalg.norm(target - eye))
        cam.azimuth = float(np.degrees(np.arctan2(fwd[1], fwd[0])))
        cam.elevation = float(np.degrees(np.arcsin(np.clip(fwd[2], -1, 1))))
        del up  # a free camera keeps world z up
        self.model.vis.global_.fovy = fov
        renderer.update_scene(self.data, cam)
        return renderer.render().copy()

    def close(self) -> None:
        for r, _ in self._renderers.values():
            r.close()
        self._renderers = {}


__all__ = ["RobosuiteAdapter", "quat_to_matrix"]
