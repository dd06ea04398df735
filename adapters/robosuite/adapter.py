"""robosuite 1.5 / MuJoCo adapter runtime (`sim=robosuite`): the engine hooks of the contract.

Each episode's MjModel is what builder.py's MJCF compiles to, so an episode never depends
on the one before; a scene that differs from a recent one only in body poses and masses
reuses that compiled model with them set (model_cache.py: equal to a fresh compile, bit
for bit). The arm runs the control law every adapter uses (a DLS step from the measured
state, then a stiff joint PD with MuJoCo's own gravity and Coriolis compensation),
not robosuite's OSC controller (README.md beside this file has the measured cost). So there
is no robosuite controller state to save: snapshot/restore is MuJoCo's full integration
state (mj_getState) plus the arm set-point, which is exact.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from adapters.robosuite.builder import VIEW_CAMERA, SceneModel, compose_robot
from adapters.robosuite.model_cache import ModelCache
from adapters.robosuite.settings import RobosuiteSettings
from harness.kernel import scipy_rotation as sr
from harness.kernel.engine_hooks import Kinematics, RawContact
from harness.kernel.geometry import Pose
from harness.kernel.robot import ARM_REST, pad_pose_from_ee
from harness.kernel.scene import Scene
from harness.kernel.sim import AdapterConfig, PadSensor, SimAdapter
from harness.kernel.types import BodyState, RobotState, SimState


def _frame_pose(pos: np.ndarray, xmat: np.ndarray) -> Pose:
    """A MuJoCo frame (position, row-major 3x3 matrix) as a Pose, its quaternion exactly
    scipy's from_matrix (scipy_rotation, without scipy's per-call cost)."""
    return Pose.from_arrays(pos.copy(), np.array(sr.matrix_quat(xmat.reshape(3, 3))))


class RobosuiteAdapter(SimAdapter):
    name = "robosuite"
    settings = RobosuiteSettings

    def __init__(self, config: AdapterConfig | None = None,
                 sensor: PadSensor | None = None) -> None:
        super().__init__(config, sensor)
        import mujoco

        self._mj = mujoco
        self._template = compose_robot(self.engine, self.config.gripper)
        self._scene_model = SceneModel(self.engine, self.config.pad_torsion_length)
        self._models = ModelCache(mujoco)
        self.model = self.data = None
        self._renderers: dict[tuple[int, int], Any] = {}

    # ------------------------------------------------------------------ build
    def _build(self, scene: Scene) -> None:
        mj = self._mj
        self.model = self._models.model(self._scene_model.xml(self._template, scene))
        self.data = mj.MjData(self.model)
        m = self.model
        self._arm_qpos = [m.joint(f"robot0_joint{i}").qposadr[0] for i in range(1, 8)]
        self._arm_dof = [m.joint(f"robot0_joint{i}").dofadr[0] for i in range(1, 8)]
        self._finger_qpos = [m.joint(f"gripper0_finger_joint{i}").qposadr[0] for i in (1, 2)]
        self._arm_act = [m.actuator(f"robot0_torq_j{i}").id for i in range(1, 8)]
        self._finger_act = [m.actuator(f"gripper0_gripper_finger_joint{i}").id
                            for i in (1, 2)]
        self._site = m.site("harness_grasp").id
        self._camera = m.camera(VIEW_CAMERA).id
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
        self._q_target = ARM_REST.copy()
        self._set_robot(ARM_REST, self.gripper_command)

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
        d = self.data
        return _frame_pose(d.site_xpos[self._site], d.site_xmat[self._site])

    def _jacobian(self) -> np.ndarray:
        jp, jr = np.zeros((3, self.model.nv)), np.zeros((3, self.model.nv))
        self._mj.mj_jacSite(self.model, self.data, jp, jr, self._site)
        return np.vstack([jp[:, self._arm_dof], jr[:, self._arm_dof]])

    @contextmanager
    def _kinematics(self) -> Iterator[Kinematics]:
        """Kinematics only (mj_kinematics, mj_comPos) on the live data, put back after."""
        d, mj = self.data, self._mj
        saved = d.qpos.copy()

        def at(q: np.ndarray):
            d.qpos[self._arm_qpos] = q
            mj.mj_kinematics(self.model, d)
            mj.mj_comPos(self.model, d)
            return self._site_pose(), self._jacobian

        try:
            yield at
        finally:
            d.qpos[:] = saved
            mj.mj_forward(self.model, d)

    def _arm_now(self) -> tuple[np.ndarray, Pose, np.ndarray]:
        return self.data.qpos[self._arm_qpos].copy(), self._site_pose(), self._jacobian()

    def _actuate(self, q_now: np.ndarray, q_target: np.ndarray) -> None:
        d, m, mj = self.data, self.model, self._mj
        self._q_target = q_target
        d.ctrl[self._finger_act] = [self.gripper_command, -self.gripper_command]
        # The servo set-point ramps to the target over half the period instead of jumping:
        # a jump makes these stiff servos accelerate the hand at ~100 m/s^2 for a few ms,
        # which shook held objects loose (a block slid 1.9 cm in a 5 cm lift at 8x the
        # grip it needs; with the ramp, 1 mm).
        ramp = max(1, int(self.engine.setpoint_ramp * self.substeps))
        step = q_target - q_now
        for k in range(self.substeps):
            d.ctrl[self._arm_act] = q_now + step * min(1.0, (k + 1) / ramp)
            self._substep()
        # mj_step leaves poses, Jacobians and contacts as they were *before* its last
        # integration; recompute them so every reading (and the next command) is current.
        mj.mj_forward(m, d)

    def _physics_step(self) -> None:
        self._mj.mj_step(self.model, self.data)

    # ------------------------------------------------------------------ state
    def _read_state(self) -> SimState:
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
            pose = _frame_pose(d.xpos[bid], d.xmat[bid])
            bodies[name] = BodyState(pose, vel[3:].copy(), vel[:3].copy())
        joints = {k: float(d.qpos[adr]) for k, (_, adr) in self._links.items()}
        return SimState(self.step_count, robot, bodies, joints)

    def _place_body(self, name: str, pose: Pose) -> None:
        if name not in self._free:
            raise KeyError(f"unknown dynamic body {name!r}; valid: {sorted(self._free)}")
        adr = self._free[name]
        self.data.qpos[adr:adr + 7] = np.concatenate([pose.p, [pose.q[3], *pose.q[:3]]])
        dof = self.model.joint(f"{name}__free").dofadr[0]
        self.data.qvel[dof:dof + 6] = 0.0
        self._mj.mj_forward(self.model, self.data)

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

    # ------------------------------------------------------------------ cameras
    def _render_view(self, eye, target, up, fov_deg, width, height) -> np.ndarray:
        """The view camera put at eye, looking at target with up (MuJoCo cameras look
        along their -z with y up), then rendered offscreen."""
        mj, m = self._mj, self.model
        key = (width, height)
        if key not in self._renderers or self._renderers[key][1] is not m:
            self._renderers[key] = (mj.Renderer(m, height, width), m)
        renderer = self._renderers[key][0]
        fwd = (target - eye) / np.linalg.norm(target - eye)
        right = np.cross(fwd, up)
        right /= np.linalg.norm(right)
        frame = np.column_stack([right, np.cross(right, fwd), -fwd])
        q = Rotation.from_matrix(frame).as_quat()
        m.cam_pos[self._camera] = eye
        m.cam_quat[self._camera] = [q[3], q[0], q[1], q[2]]
        m.cam_fovy[self._camera] = fov_deg
        mj.mj_camlight(m, self.data)  # the camera's world pose from the new model values
        renderer.update_scene(self.data, camera=self._camera)
        return renderer.render().copy()

    def close(self) -> None:
        for r, _ in self._renderers.values():
            r.close()
        self._renderers = {}
