"""Rigid transforms shared by adapters, tasks and the tactile model.

Quaternions are (x, y, z, w), the convention of PyBullet and SciPy; adapters for engines
with (w, x, y, z) quaternions convert at their boundary, never inside the harness.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation


def _vec(x, n: int) -> np.ndarray:
    if type(x) is np.ndarray and x.dtype == np.float64 and x.shape == (n,):
        return x  # the common case, and what asarray + reshape would give back anyway
    a = np.asarray(x, dtype=float).reshape(-1)
    if a.shape != (n,):
        raise ValueError(f"expected {n} numbers, got shape {np.shape(x)}: {x!r}")
    return a


def norm(v) -> float:
    """Euclidean length of a vector: sqrt(v . v), exactly what np.linalg.norm computes for
    one, without its argument handling (a few microseconds a call, in the inner loops)."""
    if type(v) is np.ndarray and v.ndim == 1 and v.dtype == np.float64:
        return math.sqrt(v.dot(v))
    return float(np.linalg.norm(v))


def _unit(q: np.ndarray) -> np.ndarray:
    """q / |q|, |q| as sqrt(q . q): exactly what np.linalg.norm computes for a vector."""
    length = math.sqrt(q.dot(q))
    if not 1e-9 <= length < math.inf:
        raise ValueError(f"quaternion must be finite and non-zero, got {q!r}")
    return q / length


def _floats(a) -> list[float]:
    return a.tolist() if isinstance(a, np.ndarray) else [float(v) for v in a]


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (x, y, z, w) quaternions: the rotation b, then a. On Python
    floats (the same IEEE arithmetic as numpy scalars, at a fraction of the cost)."""
    ax, ay, az, aw = _floats(a)
    bx, by, bz, bw = _floats(b)
    return np.array([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz])


def quat_conj(q: np.ndarray) -> np.ndarray:
    return np.array([-q[0], -q[1], -q[2], q[3]])


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors v (3,) or (N, 3) by unit quaternion q. Written out by hand: this is
    the innermost loop of contact conversion, and np.cross costs ~20 us a call."""
    v = np.asarray(v, dtype=float)
    if v.ndim != 1:
        return v @ quat_to_matrix(q).T
    x, y, z, w = _floats(q)
    vx, vy, vz = v.tolist()
    tx, ty, tz = 2.0 * (y * vz - z * vy), 2.0 * (z * vx - x * vz), 2.0 * (x * vy - y * vx)
    return np.array([vx + w * tx + (y * tz - z * ty), vy + w * ty + (z * tx - x * tz),
                     vz + w * tz + (x * ty - y * tx)])


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def quat_from_rotvec(r: np.ndarray) -> np.ndarray:
    angle = norm(r)
    if angle < 1e-12:
        return np.array([0.5 * r[0], 0.5 * r[1], 0.5 * r[2], 1.0]) / np.sqrt(
            1.0 + 0.25 * angle * angle)
    axis = r / angle
    return np.concatenate([axis * np.sin(angle / 2.0), [np.cos(angle / 2.0)]])


def quat_to_rotvec(q: np.ndarray) -> np.ndarray:
    q = q if q[3] >= 0 else -q  # the shorter way round
    s = norm(q[:3])
    if s < 1e-12:
        return 2.0 * q[:3]
    return q[:3] / s * (2.0 * np.arctan2(s, q[3]))


@dataclass(frozen=True)
class Pose:
    """A rigid transform: position p (m) and unit quaternion q (x, y, z, w)."""

    p: np.ndarray = field(default_factory=lambda: np.zeros(3))
    q: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))

    def __post_init__(self) -> None:
        object.__setattr__(self, "p", _vec(self.p, 3))
        object.__setattr__(self, "q", _unit(_vec(self.q, 4)))

    @classmethod
    def from_arrays(cls, p: np.ndarray, q: np.ndarray) -> "Pose":
        """The same pose as Pose(p, q) for float64 arrays p (3,) and q (4,) the caller has
        just made, without the constructor's conversions: several hundred poses are made
        every control step, and the checks were most of their cost."""
        pose = object.__new__(cls)
        object.__setattr__(pose, "p", p)
        object.__setattr__(pose, "q", _unit(q))
        return pose

    @staticmethod
    def from_euler(p, rpy, degrees: bool = False) -> "Pose":
        """Extrinsic roll-pitch-yaw about world x, y, z."""
        return Pose(p, Rotation.from_euler("xyz", rpy, degrees=degrees).as_quat())

    @property
    def rotation(self) -> Rotation:
        return Rotation.from_quat(self.q)

    @property
    def matrix(self) -> np.ndarray:
        return quat_to_matrix(self.q)

    def inv(self) -> "Pose":
        qi = quat_conj(self.q)
        return Pose.from_arrays(-quat_rotate(qi, self.p), qi)

    def __mul__(self, other: "Pose") -> "Pose":
        return Pose.from_arrays(self.p + quat_rotate(self.q, other.p), quat_mul(self.q, other.q))

    def apply(self, points) -> np.ndarray:
        """Transform points (3,) or (N, 3) from this frame to the parent frame."""
        return quat_rotate(self.q, np.asarray(points, dtype=float)) + self.p

    def rotate(self, vectors) -> np.ndarray:
        """Rotate (not translate) vectors (3,) or (N, 3) into the parent frame."""
        return quat_rotate(self.q, np.asarray(vectors, dtype=float))

    def axis(self, i: int) -> np.ndarray:
        """Column i of the rotation matrix: this frame's x (0), y (1) or z (2) axis."""
        return self.matrix[:, i]

    def frozen(self) -> "Pose":
        """This pose with read-only arrays: for poses cached and shared between callers."""
        self.p.setflags(write=False)
        self.q.setflags(write=False)
        return self

    def as_array(self) -> np.ndarray:
        return np.concatenate([self.p, self.q])

    def to_dict(self) -> dict:
        return {"p": self.p.tolist(), "q": self.q.tolist()}


def heading(pose: Pose) -> float:
    """The yaw about world z of a frame's x axis."""
    x = pose.axis(0)
    return float(np.arctan2(x[1], x[0]))


def rotation_distance(q1, q2) -> float:
    """Angle (rad) of the relative rotation between two quaternions."""
    d = abs(float(np.dot(_vec(q1, 4), _vec(q2, 4))))
    return 2.0 * float(np.arccos(min(1.0, d)))


def pose_error(a: Pose, b: Pose) -> tuple[float, float]:
    """(position error in m, rotation error in rad) between two poses."""
    return norm(a.p - b.p), rotation_distance(a.q, b.q)


def apply_delta_rotation(q, drpy) -> np.ndarray:
    """Compose a world-frame rotation-vector increment onto orientation q (the delta_ee
    rule: droll, dpitch, dyaw are, to first order, increments about world x, y, z)."""
    return quat_mul(quat_from_rotvec(_vec(drpy, 3)), _vec(q, 4))


def rotation_delta(q_from, q_to) -> np.ndarray:
    """World-frame rotation vector taking q_from to q_to (inverse of apply_delta_rotation)."""
    return quat_to_rotvec(quat_mul(_vec(q_to, 4), quat_conj(_vec(q_from, 4))))
