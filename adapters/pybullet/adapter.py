"""PyBullet adapter: the embedded default simulator.

240 Hz physics (12 substeps per 20 Hz control step), arm joints servoed to an IK solution
of the delta_ee target, fingers under the common compliant servo in torque mode, and
in-memory saveState/restoreState, which is exact in PyBullet (contact caches included).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pybullet as pb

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
from harness.geometry import Pose, rotation_delta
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
    centre_of_mass,
)
from harness.types import CAMERAS, BodyState, RobotState, SimState

ARM_JOINTS = list(range(7))
FINGER_JOINTS = (9, 10)  # left, right
EE_LINK = 11
PAD_LINKS = {"left": 9, "right": 10}
ARM_EFFORT = np.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0])

DEFAULT_ENGINE = {
    "physics_hz": 240.0,
    "solver_iterations": 50,
    "arm_position_gain": 0.3,
    "pad_friction": 1.0,  # PyBullet multiplies the two bodies' coefficients
    "detailed_visuals": False,  # True: the 9 MB visual meshes (slower resets, see panda_urdf)
}


def pybullet_panda_urdf(detailed_visuals: bool) -> str:
    """From pybullet_data's Panda. Its visuals default to the convex collision meshes: the
    detailed visual meshes are 9 MB of OBJ that PyBullet re-parses at every episode's clean
    rebuild (60 ms against 10 ms), for images a policy sees at 128 px anyway."""
    import pybullet_data

    return tactile_panda_urdf(Path(pybullet_data.getDataPath()) / "franka_panda" / "panda.urdf",
                              "package://meshes/", "pybullet",
                              visual_from_collision=not detailed_visuals)


class PyBulletAdapter(SimAdapter):
    name = "pybullet"

    def __init__(self, config: AdapterConfig | None = None) -> None:
        super().__init__(config)
        unknown = set(self.config.engine) - set(DEFAULT_ENGINE)
        if unknown:
            raise ValueError(f"unknown pybullet engine settings {sorted(unknown)}; "
                             f"valid: {sorted(DEFAULT_ENGINE)}")
        self.engine = {**DEFAULT_ENGINE, **self.config.engine}
        self.substeps = int(round(self.engine["physics_hz"] / self.config.control_hz))
        self.client = pb.connect(pb.DIRECT)
        self._urdf = pybullet_panda_urdf(bool(self.engine["detailed_visuals"]))
        self.robot = -1
        self._bodies: dict[str, int] = {}  # scene name -> body id
        self._links: dict[str, tuple[int, int]] = {}  # "art/link" -> (body id, link index)
        self._names: dict[tuple[int, int], str] = {}  # (body id, link index) -> scene name
        self._head = None

    # ------------------------------------------------------------------ build
    def _build(self, scene: Scene) -> None:
        c = self.client
        pb.resetSimulation(physicsClientId=c)
        pb.setPhysicsEngineParameter(fixedTimeStep=1.0 / self.engine["physics_hz"],
                                     numSolverIterations=self.engine["solver_iterations"],
                                     deterministicOverlappingPairs=1, physicsClientId=c)
        pb.setGravity(0, 0, -9.81, physicsClientId=c)
        self.robot = pb.loadURDF(self._urdf, basePosition=[0, 0, 0], useFixedBase=True,
                                 flags=pb.URDF_ENABLE_CACHED_GRAPHICS_SHAPES, physicsClientId=c)
        for j in FINGER_JOINTS:  # free the fingers from PyBullet's default velocity motors
            pb.setJointMotorControl2(self.robot, j, pb.VELOCITY_CONTROL, force=0.0,
                                     physicsClientId=c)
            pb.changeDynamics(self.robot, j, lateralFriction=self.engine["pad_friction"],
                              spinningFriction=self.config.pad_torsion_length,
                              jointDamping=0.0, physicsClientId=c)
        self._bodies, self._links, self._names = {}, {}, {}
        for body in scene.bodies:
            self._bodies[body.name] = self._make_body(body)
            self._names[(self._bodies[body.name], -1)] = body.name
        for art in scene.articulations:
            self._make_articulation(art)
        self._head = scene.head_camera
        self._invalidate()
        self._set_robot(ARM_REST, self.gripper_command)

    def _shape_args(self, shape: Shape, visual: bool) -> dict:
        g = shape.geometry
        if isinstance(g, Box):
            args = {"shapeType": pb.GEOM_BOX, "halfExtents": list(g.half_extents)}
        elif isinstance(g, (Cylinder, Capsule)):
            kind = pb.GEOM_CYLINDER if isinstance(g, Cylinder) else pb.GEOM_CAPSULE
            args = {"shapeType": kind, "radius": g.radius,
                    ("length" if visual else "height"): g.length}
        elif isinstance(g, Sphere):
            args = {"shapeType": pb.GEOM_SPHERE, "radius": g.radius}
        elif isinstance(g, Mesh):
            args = {"shapeType": pb.GEOM_MESH, "fileName": g.path, "meshScale": list(g.scale)}
        else:
            raise TypeError(f"unsupported geometry {g!r}")
        return args

    def _shapes(self, shapes: tuple[Shape, ...]) -> tuple[int, int]:
        """Collision and visual shape ids; several shapes become one compound."""
        c = self.client
        if len(shapes) == 1:
            s = shapes[0]
            col = pb.createCollisionShape(**self._shape_args(s, False),
                                          collisionFramePosition=s.local_pose.p.tolist(),
                                          collisionFrameOrientation=s.local_pose.q.tolist(),
                                          physicsClientId=c)
            vis = pb.createVisualShape(**self._shape_args(s, True), rgbaColor=list(s.rgba),
                                       visualFramePosition=s.local_pose.p.tolist(),
                                       visualFrameOrientation=s.local_pose.q.tolist(),
                                       physicsClientId=c)
            return col, vis
        kinds = [self._shape_args(s, False) for s in shapes]
        common = {
            "shapeTypes": [k["shapeType"] for k in kinds],
            "halfExtents": [k.get("halfExtents", [0, 0, 0]) for k in kinds],
            "radii": [k.get("radius", 0.0) for k in kinds],
            "lengths": [k.get("height", 0.0) for k in kinds],
            "fileNames": [k.get("fileName", "") for k in kinds],
            "meshScales": [k.get("meshScale", [1, 1, 1]) for k in kinds],
        }
        positions = [s.local_pose.p.tolist() for s in shapes]
        orientations = [s.local_pose.q.tolist() for s in shapes]
        col = pb.createCollisionShapeArray(**common, collisionFramePositions=positions,
                                           collisionFrameOrientations=orientations,
                                           physicsClientId=c)
        vis = pb.createVisualShapeArray(**common, visualFramePositions=positions,
                                        visualFrameOrientations=orientations,
                                        physicsClientId=c)
        return col, vis

    def _make_body(self, body: Body) -> int:
        c = self.client
        col, vis = self._shapes(body.shapes)
        bid = pb.createMultiBody(baseMass=body.mass, baseCollisionShapeIndex=col,
                                 baseVisualShapeIndex=vis, basePosition=body.pose.p.tolist(),
                                 baseOrientation=body.pose.q.tolist(), physicsClientId=c)
        # PyBullet multiplies the pair's spinning coefficients: mu here times the pad's
        # torsion length gives the soft-finger torque mu * F_n * length (static bodies: 0).
        pb.changeDynamics(bid, -1, lateralFriction=body.friction, restitution=body.restitution,
                          spinningFriction=0.0 if body.static else body.friction,
                          physicsClientId=c)
        if len(body.shapes) > 1:
            pb.changeVisualShape(bid, -1, rgbaColor=list(body.shapes[0].rgba), physicsClientId=c)
        return bid

    def _make_articulation(self, art: Articulation) -> None:
        c = self.client
        base_col, base_vis = self._shapes(art.base_shapes)
        index = {"base": 0}
        masses, cols, viss, poss, orns, parents, types, axes = [], [], [], [], [], [], [], []
        for i, link in enumerate(art.links):
            col, vis = self._shapes(link.shapes)
            masses.append(link.mass)
            cols.append(col)
            viss.append(vis)
            poss.append(link.joint_pose.p.tolist())
            orns.append(link.joint_pose.q.tolist())
            parents.append(index[link.parent])
            types.append(pb.JOINT_REVOLUTE if link.joint_type == "revolute" else pb.JOINT_PRISMATIC)
            axes.append(list(link.axis))
            index[link.name] = i + 1
        n = len(art.links)
        bid = pb.createMultiBody(
            baseMass=art.base_mass, baseCollisionShapeIndex=base_col, baseVisualShapeIndex=base_vis,
            basePosition=art.pose.p.tolist(), baseOrientation=art.pose.q.tolist(),
            linkMasses=masses, linkCollisionShapeIndices=cols, linkVisualShapeIndices=viss,
            linkPositions=poss, linkOrientations=orns,
            linkInertialFramePositions=[list(centre_of_mass(link.shapes)) for link in art.links],
            linkInertialFrameOrientations=[[0, 0, 0, 1]] * n,
            linkParentIndices=parents, linkJointTypes=types, linkJointAxis=axes,
            physicsClientId=c)
        self._bodies[art.name] = bid
        self._names[(bid, -1)] = art.name
        pb.changeDynamics(bid, -1, lateralFriction=art.friction, physicsClientId=c)
        for i, link in enumerate(art.links):
            key = f"{art.name}/{link.name}"
            self._links[key] = (bid, i)
            self._names[(bid, i)] = key
            pb.changeDynamics(bid, i, lateralFriction=link.contact_friction,
                              spinningFriction=link.contact_friction,
                              jointDamping=link.damping, jointLowerLimit=link.limits[0],
                              jointUpperLimit=link.limits[1], physicsClientId=c)
            # Joint friction as a zero-velocity motor with a force cap (PyBullet's idiom).
            pb.setJointMotorControl2(bid, i, pb.VELOCITY_CONTROL, targetVelocity=0.0,
                                     force=link.friction, physicsClientId=c)

    # ------------------------------------------------------------------ robot
    def _set_robot(self, arm_q: np.ndarray, opening: float) -> None:
        c = self.client
        for j, q in zip(ARM_JOINTS, arm_q):
            pb.resetJointState(self.robot, j, float(q), 0.0, physicsClientId=c)
        for j in FINGER_JOINTS:
            pb.resetJointState(self.robot, j, float(opening), 0.0, physicsClientId=c)
        self._invalidate()

    def ik(self, ee_pose: Pose) -> np.ndarray:
        """Iterated differential IK from the rest pose (teleports the arm while solving,
        then puts it back: only for resets, never mid-episode)."""
        c = self.client
        saved = [pb.getJointState(self.robot, j, physicsClientId=c)[0] for j in ARM_JOINTS]
        q = ARM_REST.copy()
        for _ in range(100):
            self._teleport_arm(q)
            ee = self._ee_pose()
            err = np.concatenate([ee_pose.p - ee.p, rotation_delta(ee.q, ee_pose.q)])
            if np.linalg.norm(err) < 1e-7:
                break
            q = np.clip(q + self._dls_step(q, err), ARM_LOWER, ARM_UPPER)
        self._teleport_arm(np.array(saved))
        self._invalidate()
        return q

    def _teleport_arm(self, q: np.ndarray) -> None:
        for j, qj in zip(ARM_JOINTS, q):
            pb.resetJointState(self.robot, j, float(qj), physicsClientId=self.client)

    def _ee_pose(self) -> Pose:
        ls = pb.getLinkState(self.robot, EE_LINK, computeForwardKinematics=True,
                             physicsClientId=self.client)
        return Pose(ls[4], ls[5])

    def _dls_step(self, q: np.ndarray, err: np.ndarray) -> np.ndarray:
        c = self.client
        fingers = [pb.getJointState(self.robot, j, physicsClientId=c)[0] for j in FINGER_JOINTS]
        zeros = [0.0] * 9
        lin, ang = pb.calculateJacobian(self.robot, EE_LINK, [0.0, 0.0, 0.0],
                                        list(q) + fingers, zeros, zeros, physicsClientId=c)
        jac = np.vstack([np.asarray(lin)[:, :7], np.asarray(ang)[:, :7]])
        return dls_joint_step(jac, err, q)

    def _drive(self, ee_target: Pose) -> None:
        c = self.client
        q = np.array([s[0] for s in pb.getJointStates(self.robot, ARM_JOINTS, physicsClientId=c)])
        ee = self._ee_pose()
        err = np.concatenate([ee_target.p - ee.p, rotation_delta(ee.q, ee_target.q)])
        q_target = np.clip(q + self._dls_step(q, err), ARM_LOWER, ARM_UPPER)
        pb.setJointMotorControlArray(
            self.robot, ARM_JOINTS, pb.POSITION_CONTROL, targetPositions=q_target.tolist(),
            forces=ARM_EFFORT.tolist(), positionGains=[self.engine["arm_position_gain"]] * 7,
            physicsClientId=c)
        servo = self.config.gripper
        for _ in range(self.substeps):
            js = pb.getJointStates(self.robot, FINGER_JOINTS, physicsClientId=c)
            forces = [servo.force(self.gripper_command, s[0], s[1]) for s in js]
            pb.setJointMotorControlArray(self.robot, FINGER_JOINTS, pb.TORQUE_CONTROL,
                                         forces=forces, physicsClientId=c)
            pb.stepSimulation(physicsClientId=c)
        self._invalidate()

    def engine_step(self) -> None:
        for _ in range(self.substeps):
            pb.stepSimulation(physicsClientId=self.client)
        self._invalidate()

    # ------------------------------------------------------------------ state
    def _read_state(self) -> SimState:
        c = self.client
        js = pb.getJointStates(self.robot, ARM_JOINTS + list(FINGER_JOINTS), physicsClientId=c)
        ls = pb.getLinkState(self.robot, EE_LINK, computeForwardKinematics=True,
                             physicsClientId=c)
        ee = Pose(ls[4], ls[5])
        opening = 0.5 * (js[7][0] + js[8][0])
        pads = {pad: pad_pose_from_ee(ee, opening_i, pad)
                for pad, opening_i in (("left", js[7][0]), ("right", js[8][0]))}
        robot = RobotState(np.array([s[0] for s in js[:7]]), ee, float(opening),
                           float(self.gripper_command), pads)
        bodies: dict[str, BodyState] = {}
        for name, bid in self._bodies.items():
            pos, orn = pb.getBasePositionAndOrientation(bid, physicsClientId=c)
            lin, ang = pb.getBaseVelocity(bid, physicsClientId=c)
            bodies[name] = BodyState(Pose(pos, orn), np.array(lin), np.array(ang))
        joints: dict[str, float] = {}
        for key, (bid, i) in self._links.items():
            joints[key] = float(pb.getJointState(bid, i, physicsClientId=c)[0])
            ls_i = pb.getLinkState(bid, i, computeLinkVelocity=1, computeForwardKinematics=True,
                                   physicsClientId=c)
            bodies[key] = BodyState(Pose(ls_i[4], ls_i[5]), np.array(ls_i[6]), np.array(ls_i[7]))
        return SimState(self.step_count, robot, bodies, joints)

    def set_body_pose(self, name: str, pose: Pose) -> None:
        if name not in self._bodies:
            raise KeyError(f"unknown body {name!r}; valid: {sorted(self._bodies)}")
        c = self.client
        pb.resetBasePositionAndOrientation(self._bodies[name], pose.p.tolist(), pose.q.tolist(),
                                           physicsClientId=c)
        pb.resetBaseVelocity(self._bodies[name], [0, 0, 0], [0, 0, 0], physicsClientId=c)
        self._invalidate()
        self._remember_poses()

    def _raw_contacts(self, pad: str) -> list[RawContact]:
        out = []
        pts = pb.getContactPoints(bodyA=self.robot, linkIndexA=PAD_LINKS[pad],
                                  physicsClientId=self.client)
        for p in pts:
            body = self._names.get((p[2], p[4]), "robot")
            point = 0.5 * (np.array(p[5]) + np.array(p[6]))
            normal_out = -np.array(p[7])  # PyBullet's normal points from B to A (the pad)
            # PyBullet's lateral friction directions give the force on the pad (body A);
            # the contract reports the force on the object, hence the minus.
            friction = -(p[10] * np.array(p[11]) + p[12] * np.array(p[13]))
            out.append(RawContact(body, point, normal_out, -float(p[8]), float(p[9]), friction))
        return out

    # ------------------------------------------------------------------ snapshot
    def _engine_snapshot(self) -> Any:
        return pb.saveState(physicsClientId=self.client)

    def _engine_restore(self, state: Any) -> None:
        pb.restoreState(stateId=state, physicsClientId=self.client)
        self._invalidate()

    def release(self, snapshot) -> None:
        pb.removeState(snapshot.engine_state, physicsClientId=self.client)

    # ------------------------------------------------------------------ cameras
    def render(self, camera: str, width: int, height: int) -> np.ndarray:
        if camera not in CAMERAS:
            raise ValueError(f"unknown camera {camera!r}; valid: {list(CAMERAS)}")
        if camera == "head":
            h = self._head
            eye, target, up, fov = h.eye, h.target, h.up, h.fov_deg
        else:
            ee = self.state().robot.ee_pose
            eye = ee.apply([0.08, 0.0, -0.10]).tolist()
            target = ee.apply([0.0, 0.0, 0.08]).tolist()
            up = (-ee.axis(0)).tolist()
            fov = 75.0
        view = pb.computeViewMatrix(eye, target, up, physicsClientId=self.client)
        proj = pb.computeProjectionMatrixFOV(fov, width / height, 0.01, 5.0,
                                             physicsClientId=self.client)
        img = pb.getCameraImage(width, height, view, proj, renderer=pb.ER_TINY_RENDERER,
                                physicsClientId=self.client)
        rgba = np.reshape(np.asarray(img[2], dtype=np.uint8), (height, width, 4))
        return rgba[:, :, :3].copy()

    def close(self) -> None:
        if self.client >= 0:
            pb.disconnect(physicsClientId=self.client)
            self.client = -1
