"""SciPy's Rotation arithmetic for single rotations, bit for bit, on Python floats.

The task scripts were written with scipy.spatial.transform.Rotation, and their episodes
(hence every published table) depend on its exact rounding. For one rotation at a time
scipy costs ~20 us a call in argument handling; the scripts make several per policy step
and eight steps per chunk. These functions do the same operations in the same order as
scipy's compiled backend (1.17: from_rotvec with its small-angle series, from_quat's
normalisation, composition with a re-normalisation, single-axis from_euler, from_matrix
for a proper rotation matrix), ~20x cheaper. tests/test_scipy_rotation.py compares them
with scipy on random rotations, so an upgrade of scipy that rounds differently fails
there first.
"""

from __future__ import annotations

import math

import numpy as np

Quat = list[float]  # (x, y, z, w)


def _norm4(q: Quat) -> float:
    return math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])


def unit_quat(q) -> Quat:
    """Rotation.from_quat(q).as_quat()."""
    q = [float(v) for v in q]
    n = _norm4(q)
    if n == 0.0:
        raise ValueError("Found zero norm quaternions in `quat`.")
    return [v / n for v in q]


def rotvec_quat(r) -> Quat:
    """Rotation.from_rotvec(r).as_quat() (not re-normalised, as in scipy)."""
    x, y, z = (float(v) for v in r)
    angle = math.sqrt(x * x + y * y + z * z)
    if angle <= 1e-3:  # scipy's Taylor series of sin(angle / 2) / angle
        a2 = angle * angle
        scale = 0.5 - a2 / 48 + a2 * a2 / 3840
    else:
        scale = math.sin(angle / 2) / angle
    return [x * scale, y * scale, z * scale, math.cos(angle / 2)]


def axis_quat(axis: str, angle: float) -> Quat:
    """Rotation.from_euler(axis, angle).as_quat() for one axis 'x', 'y' or 'z'."""
    q = [0.0, 0.0, 0.0, math.cos(angle / 2)]
    q["xyz".index(axis)] = math.sin(angle / 2)
    return q


def compose(p: Quat, q: Quat) -> np.ndarray:
    """(Rotation p * Rotation q).as_quat(): q first, then p, normalised, for quaternions as
    scipy holds them (from unit_quat, rotvec_quat, axis_quat or a Rotation's as_quat)."""
    c0 = p[1] * q[2] - p[2] * q[1]
    c1 = p[2] * q[0] - p[0] * q[2]
    c2 = p[0] * q[1] - p[1] * q[0]
    r = [p[3] * q[0] + q[3] * p[0] + c0, p[3] * q[1] + q[3] * p[1] + c1,
         p[3] * q[2] + q[3] * p[2] + c2,
         p[3] * q[3] - p[0] * q[0] - p[1] * q[1] - p[2] * q[2]]
    return np.array(unit_quat(r))


def matrix_quat(m: np.ndarray) -> Quat:
    """Rotation.from_matrix(m).as_quat() for a 3x3 matrix. A matrix that is not plainly a
    rotation (scipy would orthogonalise it by SVD, or refuse it) goes to scipy itself."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = np.asarray(m, dtype=float).tolist()
    det = (m00 * (m11 * m22 - m12 * m21) - m01 * (m10 * m22 - m12 * m20)
           + m02 * (m10 * m21 - m11 * m20))
    # how far m m^T is from the identity (a row's dot with itself and the others)
    off = max(abs(m00 * m00 + m01 * m01 + m02 * m02 - 1.0),
              abs(m10 * m10 + m11 * m11 + m12 * m12 - 1.0),
              abs(m20 * m20 + m21 * m21 + m22 * m22 - 1.0),
              abs(m00 * m10 + m01 * m11 + m02 * m12), abs(m00 * m20 + m01 * m21 + m02 * m22),
              abs(m10 * m20 + m11 * m21 + m12 * m22))
    if not (abs(det - 1.0) < 1e-6 and off < 1e-13):  # scipy's own path, whatever it does
        from scipy.spatial.transform import Rotation

        return Rotation.from_matrix(m).as_quat().tolist()
    trace = m00 + m11 + m22
    decision = [m00, m11, m22, trace]
    choice = decision.index(max(decision))  # the first of equal ones, as scipy's argmax
    if choice == 0:
        q = [1 - trace + 2 * m00, m10 + m01, m20 + m02, m21 - m12]
    elif choice == 1:
        q = [m10 + m01, 1 - trace + 2 * m11, m21 + m12, m02 - m20]
    elif choice == 2:
        q = [m20 + m02, m21 + m12, 1 - trace + 2 * m22, m10 - m01]
    else:
        q = [m21 - m12, m02 - m20, m10 - m01, 1 + trace]
    return unit_quat(q)
