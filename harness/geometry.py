"""Rigid transforms shared by adapters, tasks and the tactile model.

Quaternions are (x, y, z, w), the convention of PyBullet and SciPy; adapters for engines
with (w, x, y, z) quaternions convert at their boundary, never inside the harness.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation


def _vec(x, n: int) -> np.ndarray:
    a = np.asarray(x, dtype=float).reshape(-1)
    if a.shape != (n,):
        raise ValueError(f"expected {n} numbers, got shape {np.shape(x)}: {x!r}")
    return a


@dataclass(frozen=True)
class Pose:
    """A rigid transform: position p (m) and unit quaternion q (x, y, z, w)."""

    p: np.ndarray = field(default_factory=lambda: np.zeros(3))
    q: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))

    def __post_init__(self) -> None:
        object.__setattr__(self, "p", _vec(self.p, 3))
        q = _vec(self.q, 4)
        norm = np.linalg.norm(q)
        if not np.isfinite(norm) or norm < 1e-9:
            raise ValueError(f"quaternion must be finite and non-zero, got {q!r}")
        object.__setattr__(self, "q", q / norm)

    @staticmethod
    def from_euler(p, rpy, degrees: bool = False) -> "Pose":
        """Extrinsic roll-pitch-yaw about world x, y, z."""
        return Pose(p, Rotation.from_euler("xyz", rpy, degrees=degrees).as_quat())

    @property
    def rotation(self) -> Rotation:
        return Rotation.from_quat(self.q)

    @property
    def matrix(self) -> np.ndarray:
        return self.rotation.as_matrix()

    def inv(self) -> "Pose":
        r_inv = self.rotation.inv()
        return Pose(-r_inv.apply(self.p), r_inv.as_quat())

    def __mul__(self, other: "Pose") -> "Pose":
        r = self.rotation
        return Pose(self.p + r.apply(other.p), (r * other.rotation).as_quat())

    def apply(self, points) -> np.ndarray:
        """Transform points (3,) or (N, 3) from this frame to the parent frame."""
        return self.rotation.apply(points) + self.p

    def axis(self, i: int) -> np.ndarray:
        """Column i of the rotation matrix: this frame's x (0), y (1) or z (2) axis."""
        return self.matrix[:, i]

    def as_array(self) -> np.ndarray:
        return np.concatenate([self.p, self.q])

    def to_dict(self) -> dict:
        return {"p": self.p.tolist(), "q": self.q.tolist()}


def rotation_distance(q1, q2) -> float:
    """Angle (rad) of the relative rotation between two quaternions."""
    d = abs(float(np.dot(_vec(q1, 4), _vec(q2, 4))))
    return 2.0 * float(np.arccos(min(1.0, d)))


def pose_error(a: Pose, b: Pose) -> tuple[float, float]:
    """(position error in m, rotation error in rad) between two poses."""
    return float(np.linalg.norm(a.p - b.p)), rotation_distance(a.q, b.q)


def apply_delta_rotation(q, drpy) -> np.ndarray:
    """Compose a world-frame roll/pitch/yaw increment onto orientation q (delta_ee rule)."""
    delta = Rotation.from_rotvec(_vec(drpy, 3))
    return (delta * Rotation.from_quat(q)).as_quat()


def rotation_delta(q_from, q_to) -> np.ndarray:
    """World-frame rotation vector taking q_from to q_to (inverse of apply_delta_rotation)."""
    return (Rotation.from_quat(q_to) * Rotation.from_quat(q_from).inv()).as_rotvec()
