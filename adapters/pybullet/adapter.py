"""PyBullet adapter runtime: the engine hooks of the simulator contract.

240 Hz physics (12 substeps per 20 Hz control step), arm joints servoed to the DLS step of
the delta_ee target, fingers under the common compliant servo in torque mode, and in-memory
saveState/restoreState (exact but for compound shapes, README.md). A reset keeps the loaded
robot and rebuilds only the scene (builder.py builds it).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

from adapters.pybullet import builder
from adapters.pybullet.builder import FINGER_JOINTS, Built
from adapters.pybullet.engine import pb
from adapters.pybullet.settings import PyBulletSettings
from harness.kernel.engine_hooks import Kinematics, RawContact
from harness.kernel.geometry import Pose
from harness.kernel.robot import ARM_EFFORT, ARM_REST, pad_pose_from_ee
from harness.kernel.scene import Scene
from harness.kernel.sim import AdapterConfig, PadSensor, SimAdapter
from harness.kernel.types import BodyState, RobotState, SimState

ARM_JOINTS = list(range(7))
EE_LINK = 11
PAD_LINKS = {"left": 9, "right": 10}
# With keep_robot, a reset removes the last scene's bodies, but PyBullet keeps their shapes
# (about 45 KB a scene); a clean reload every this many scenes bounds that at a few MB.
RELOAD_EVERY = 100


class PyBulletAdapter(SimAdapter):
    name = "pybullet"
    settings = PyBulletSettings

    def __init__(self, config: AdapterConfig | None = None,
                 sensor: PadSensor | None = None) -> None:
        super().__init__(config, sensor)
        self.client = pb.connect(pb.DIRECT)
        self._urdf = builder.pybullet_panda_urdf(bool(self.engine.detailed_visuals))
        self.robot = -1
        self._built = Built(-1)
        self._robot_only: int | None = None  # saved state of the freshly loaded robot alone
        self._scenes_since_load = 0

    # ------------------------------------------------------------------ build
    def _build(self, scene: Scene) -> None:
        c = self.client
        self._scenes_since_load += 1
        if self.engine.keep_robot and self._robot_only is not None \
                and self._scenes_since_load < RELOAD_EVERY:
            self._remove_scene()
            pb.restoreState(stateId=self._robot_only, physicsClientId=c)
        else:
            pb.resetSimulation(physicsClientId=c)
            self._scenes_since_load = 0
            pb.setPhysicsEngineParameter(fixedTimeStep=1.0 / self.engine.physics_hz,
                                         numSolverIterations=self.engine.solver_iterations,
                                         deterministicOverlappingPairs=1, physicsClientId=c)
            pb.setGravity(0, 0, -9.81, physicsClientId=c)
            self.robot = builder.load_robot(c, self._urdf, self.engine.pad_friction,
                                            self.config.pad_torsion_length)
            self._robot_only = pb.saveState(physicsClientId=c) if self.engine.keep_robot \
                else None
        self._built = Built(self.robot)
        for body in scene.bodies:
            builder.add_body(c, self._built, body)
        for art in scene.articulations:
            builder.add_articulation(c, self._built, art)
        self._invalidate()
        self._set_robot(ARM_REST, self.gripper_command)

    def _remove_scene(self) -> None:
        """Take the last scene's bodies out, leaving the robot."""
        c = self.client
        # Newest first: PyBullet hands freed ids back last-in first-out, so the next scene's
        # bodies get the ids (and so the contact-pair order) a fresh engine would give.
        for bid in sorted(set(self._built.bodies.values()), reverse=True):
            pb.removeBody(bid, physicsClientId=c)

    # ------------------------------------------------------------------ robot
    def _set_robot(self, arm_q: np.ndarray, opening: float) -> None:
        c = self.client
        for j, q in zip(ARM_JOINTS, arm_q):
            pb.resetJointState(self.robot, j, float(q), 0.0, physicsClientId=c)
        for j in FINGER_JOINTS:
            pb.resetJointState(self.robot, j, float(opening), 0.0, physicsClientId=c)
        self._invalidate()

    @contextmanager
    def _kinematics(self) -> Iterator[Kinematics]:
        """Teleports the arm while solving, then puts it back (resets only)."""
        c = self.client
        saved = [pb.getJointState(self.robot, j, physicsClientId=c)[0] for j in ARM_JOINTS]
        fingers = self._fingers()  # they do not move while the arm is teleported

        def at(q: np.ndarray):
            self._teleport_arm(q)
            return self._ee_pose(), lambda: self._jacobian(q, fingers)

        try:
            yield at
        finally:
            self._teleport_arm(np.array(saved))

    def _teleport_arm(self, q: np.ndarray) -> None:
        """Arm joints to q at zero velocity (one call: the IK does this 100 times)."""
        pb.resetJointStatesMultiDof(self.robot, ARM_JOINTS, [[float(qj)] for qj in q],
                                    physicsClientId=self.client)

    def _ee_pose(self) -> Pose:
        ls = pb.getLinkState(self.robot, EE_LINK, computeForwardKinematics=True,
                             physicsClientId=self.client)
        return Pose(ls[4], ls[5])

    def _fingers(self) -> list[float]:
        return [pb.getJointState(self.robot, j, physicsClientId=self.client)[0]
                for j in FINGER_JOINTS]

    def _jacobian(self, q: np.ndarray, fingers: list[float] | None = None) -> np.ndarray:
        fingers = self._fingers() if fingers is None else fingers
        zeros = [0.0] * 9
        lin, ang = pb.calculateJacobian(self.robot, EE_LINK, [0.0, 0.0, 0.0],
                                        list(q) + fingers, zeros, zeros,
                                        physicsClientId=self.client)
        return np.vstack([np.asarray(lin)[:, :7], np.asarray(ang)[:, :7]])

    def _arm_now(self) -> tuple[np.ndarray, Pose, np.ndarray]:
        q = np.array([s[0] for s in pb.getJointStates(self.robot, ARM_JOINTS,
                                                      physicsClientId=self.client)])
        return q, self._ee_pose(), self._jacobian(q)

    def _actuate(self, q_now: np.ndarray, q_target: np.ndarray) -> None:
        c = self.client
        pb.setJointMotorControlArray(
            self.robot, ARM_JOINTS, pb.POSITION_CONTROL, targetPositions=q_target.tolist(),
            forces=ARM_EFFORT.tolist(), positionGains=[self.engine.arm_position_gain] * 7,
            physicsClientId=c)
        servo = self.config.gripper
        for _ in range(self.substeps):
            js = pb.getJointStates(self.robot, FINGER_JOINTS, physicsClientId=c)
            forces = [servo.force(self.gripper_command, s[0], s[1]) for s in js]
            pb.setJointMotorControlArray(self.robot, FINGER_JOINTS, pb.TORQUE_CONTROL,
                                         forces=forces, physicsClientId=c)
            self._substep()

    def _physics_step(self) -> None:
        pb.stepSimulation(physicsClientId=self.client)

    # ------------------------------------------------------------------ state
    def _read_state(self) -> SimState:
        c = self.client
        js = pb.getJointStates(self.robot, ARM_JOINTS + list(FINGER_JOINTS), physicsClientId=c)
        ee = self._ee_pose()
        opening = 0.5 * (js[7][0] + js[8][0])
        pads = {pad: pad_pose_from_ee(ee, opening_i, pad)
                for pad, opening_i in (("left", js[7][0]), ("right", js[8][0]))}
        robot = RobotState(np.array([s[0] for s in js[:7]]), ee, float(opening),
                           float(self.gripper_command), pads)
        bodies: dict[str, BodyState] = {}
        for name, bid in self._built.bodies.items():
            pos, orn = pb.getBasePositionAndOrientation(bid, physicsClientId=c)
            lin, ang = pb.getBaseVelocity(bid, physicsClientId=c)
            bodies[name] = BodyState(Pose(pos, orn), np.array(lin), np.array(ang))
        joints: dict[str, float] = {}
        for key, (bid, i) in self._built.links.items():
            joints[key] = float(pb.getJointState(bid, i, physicsClientId=c)[0])
            ls_i = pb.getLinkState(bid, i, computeLinkVelocity=1, computeForwardKinematics=True,
                                   physicsClientId=c)
            bodies[key] = BodyState(Pose(ls_i[4], ls_i[5]), np.array(ls_i[6]), np.array(ls_i[7]))
        return SimState(self.step_count, robot, bodies, joints)

    def _place_body(self, name: str, pose: Pose) -> None:
        bodies = self._built.bodies
        if name not in bodies:
            raise KeyError(f"unknown body {name!r}; valid: {sorted(bodies)}")
        c = self.client
        pb.resetBasePositionAndOrientation(bodies[name], pose.p.tolist(), pose.q.tolist(),
                                           physicsClientId=c)
        pb.resetBaseVelocity(bodies[name], [0, 0, 0], [0, 0, 0], physicsClientId=c)

    def _raw_contacts(self, pad: str) -> list[RawContact]:
        out = []
        pts = pb.getContactPoints(bodyA=self.robot, linkIndexA=PAD_LINKS[pad],
                                  physicsClientId=self.client)
        for p in pts:
            body = self._built.names.get((p[2], p[4]), "robot")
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

    def release(self, snapshot) -> None:
        pb.removeState(snapshot.engine_state, physicsClientId=self.client)

    # ------------------------------------------------------------------ cameras
    def _render_view(self, eye, target, up, fov_deg, width, height) -> np.ndarray:
        c = self.client
        view = pb.computeViewMatrix(list(eye), list(target), list(up), physicsClientId=c)
        proj = pb.computeProjectionMatrixFOV(fov_deg, width / height, 0.01, 5.0,
                                             physicsClientId=c)
        img = pb.getCameraImage(width, height, view, proj, renderer=pb.ER_TINY_RENDERER,
                                physicsClientId=c)
        rgba = np.reshape(np.asarray(img[2], dtype=np.uint8), (height, width, 4))
        return rgba[:, :, :3].copy()

    def close(self) -> None:
        if self.client >= 0:
            pb.disconnect(physicsClientId=self.client)
            self.client = -1
