"""The robot every adapter builds, specified once: a fixed Franka Panda whose two finger pads
are GelSight-Mini-sized gels, a compliant finger servo, and the one arm-control law.

Everything an engine does not decide for itself lives here, so the adapters agree by
construction: pad geometry and pad frames, the gripper servo, the Panda's joint limits and
rest posture, the damped-least-squares step that turns a grasp-pose error into joint
targets (every adapter's per-step drive), and the reset IK.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.spatial.transform import Rotation

from harness.kernel.geometry import Pose, norm, rotation_delta
from harness.kernel.types import ACTION_DIM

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

_PAD_QUATS_IN_EE = {pad: Rotation.from_matrix(m).as_quat()
                    for pad, m in PAD_ROTATIONS_IN_EE.items()}


def pad_pose_from_ee(ee: Pose, opening: float, pad: str) -> Pose:
    """Pose of a pad's gel-surface frame, given the grasp frame and the finger opening."""
    offset = np.array([0.0, PAD_SIDE_SIGN[pad] * opening, 0.0])
    return ee * Pose.from_arrays(offset, _PAD_QUATS_IN_EE[pad])


@dataclass(frozen=True)
class GripperModel:
    """The common compliant finger servo (per finger). Values give ~20 N per cm of squeeze.

    70 N cap: the Panda hand's continuous grasp force.
    """

    stiffness: float = 2000.0  # N/m
    damping: float = 40.0  # N s/m
    max_force: float = 70.0  # N

    def force(self, q_cmd: float, q: float, qdot: float) -> float:
        f = float(self.stiffness * (q_cmd - q) - self.damping * qdot)
        # min/max rather than np.clip: the same value, and this runs on every substep
        return float(min(max(f, -self.max_force), self.max_force))


# The Panda's joint limits, the rest posture every adapter's IK pulls towards, and the
# joint torque limits of its drives (N m).
ARM_REST = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785])
ARM_LOWER = np.array([-2.9671, -1.8326, -2.9671, -3.0718, -2.9671, -0.0175, -2.9671])
ARM_UPPER = np.array([2.9671, 1.8326, 2.9671, -0.0698, 2.9671, 3.7525, 2.9671])
ARM_EFFORT = np.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0])
GRASP_IN_HAND = 0.105  # the grasp point (between the pads) down the hand's z axis


def pose_error_vector(target: Pose, current: Pose) -> np.ndarray:
    """6D world-frame error taking current to target: translation, then rotation vector."""
    return np.concatenate([target.p - current.p, rotation_delta(current.q, target.q)])


_EYE7 = np.eye(7)
_EYE7.setflags(write=False)


@lru_cache(maxsize=4)
def _damping_term(damping: float) -> np.ndarray:
    term = damping ** 2 * np.eye(6)
    term.setflags(write=False)
    return term


def dls_joint_step(jac: np.ndarray, err: np.ndarray, q: np.ndarray,
                   null_gain: float = 0.05, damping: float = 1e-2) -> np.ndarray:
    """Damped-least-squares joint step for a 6D world-frame pose error (translation, then
    rotation vector), with a weak pull towards ARM_REST in the null space (keeps the
    redundant elbow tidy). The one arm-control law every adapter uses."""
    pinv = jac.T @ np.linalg.inv(jac @ jac.T + _damping_term(damping))
    null = (_EYE7 - pinv @ jac) @ (null_gain * (ARM_REST - q))
    return pinv @ err + null


# The reset IK: every reset reaches the grasp pose within this 6D pose error (m and rad,
# one norm), or fails. 1e-6 is above every engine's own precision (PyBullet's forward
# kinematics floor at ~4e-7, PhysX/pinocchio ~1e-7, MuJoCo ~1e-9) and far below anything
# a contact sees.
IK_TOLERANCE = 1e-6
IK_MAX_ITERATIONS = 50
IK_MAX_STEP = 0.5  # rad: a longer joint step is scaled down (far from the solution only)


class IKError(ValueError):
    """A reset whose grasp pose the arm cannot reach within IK_TOLERANCE."""


def reset_ik(at, target: Pose, tol: float = IK_TOLERANCE,
             max_iterations: int = IK_MAX_ITERATIONS) -> tuple[np.ndarray, int]:
    """The joint positions closest to ARM_REST (in the joint metric) that put the grasp
    frame at `target`: min |q - rest|^2 subject to FK(q) = target, and the iterations it
    took. `at(q)` gives the grasp pose at q and its Jacobian (an adapter's kinematics hook).

    Newton steps on the pose error, each with the full null-space projection of the pull to
    the rest posture: near the solution both the pose error and the null-space residual
    vanish quadratically, so it meets its tolerance in about 8 iterations from the rest
    posture. (The per-step drive's law, dls_joint_step, pulls at gain 0.05 under damping:
    as an IK it plateaus 1-5e-5 from the pose and drifts in the null space for hundreds of
    iterations.) Raises IKError, naming the pose and the residual, if the tolerance is not
    met (an unreachable pose, or one that needs a joint past its limit)."""
    q = ARM_REST.copy()
    for i in range(max_iterations):
        ee, jacobian = at(q)
        err = pose_error_vector(target, ee)
        residual = norm(err)
        jac = jacobian()
        pinv = jac.T @ np.linalg.inv(jac @ jac.T)
        null = (_EYE7 - pinv @ jac) @ (ARM_REST - q)
        if residual < tol and norm(null) < tol:
            return q, i
        step = pinv @ err + null
        length = norm(step)
        if length > IK_MAX_STEP:
            step *= IK_MAX_STEP / length
        q = np.clip(q + step, ARM_LOWER, ARM_UPPER)
    residual = norm(pose_error_vector(target, at(q)[0]))
    if residual < tol:  # the pose is reached; the posture is as close to rest as it got
        return q, max_iterations
    raise IKError(f"the reset IK did not reach the grasp pose p={np.round(target.p, 4).tolist()} "
                  f"q={np.round(target.q, 4).tolist()} within {tol:g}: residual {residual:.2e} "
                  f"after {max_iterations} iterations (out of reach, or past a joint limit; "
                  f"q={np.round(q, 3).tolist()})")


def arm_step_towards(target: Pose, current: Pose, jac: np.ndarray, q: np.ndarray
                     ) -> np.ndarray:
    """Joint positions one DLS step from q towards target, inside the joint limits."""
    return np.clip(q + dls_joint_step(jac, pose_error_vector(target, current), q),
                   ARM_LOWER, ARM_UPPER)


def validate_action(action) -> np.ndarray:
    a = np.asarray(action, dtype=float).reshape(-1)
    if a.shape != (ACTION_DIM,):
        raise ValueError(f"delta_ee action must have {ACTION_DIM} numbers, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action has non-finite values: {a.tolist()}")
    return a
