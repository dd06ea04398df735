"""harness.kernel.scipy_rotation gives scipy's Rotation results bit for bit."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from harness.kernel import scipy_rotation as sr

RNG = np.random.default_rng(20261217)
# small angles take scipy's series branch; large ones wrap
SCALES = (1e-6, 1e-4, 9e-4, 0.1, 1.0, 3.0, 10.0)


def _rotvecs(n=3000):
    return RNG.normal(size=(n, 3)) * RNG.choice(SCALES, size=(n, 1))


def _same(a, b):
    return np.asarray(a, dtype=float).tobytes() == np.asarray(b, dtype=float).tobytes()


def test_from_rotvec_and_from_quat_are_bit_identical():
    for r, q in zip(_rotvecs(), RNG.normal(size=(3000, 4))):
        assert _same(sr.rotvec_quat(r), Rotation.from_rotvec(r).as_quat())
        assert _same(sr.unit_quat(q), Rotation.from_quat(q).as_quat())


def test_composition_is_bit_identical():
    for r, q in zip(_rotvecs(), RNG.normal(size=(3000, 4))):
        want = (Rotation.from_rotvec(r) * Rotation.from_quat(q)).as_quat()
        assert _same(sr.compose(sr.rotvec_quat(r), sr.unit_quat(q)), want)


@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_single_axis_euler_and_its_composition_are_bit_identical(axis):
    down = Rotation.from_euler("x", np.pi)
    for a in RNG.normal(size=2000) * RNG.choice(SCALES, size=2000):
        assert _same(sr.axis_quat(axis, float(a)), Rotation.from_euler(axis, a).as_quat())
        want = (Rotation.from_euler(axis, a) * down).as_quat()
        assert _same(sr.compose(sr.axis_quat(axis, float(a)), list(down.as_quat())), want)


def test_from_matrix_is_bit_identical_including_ties_and_non_rotations():
    mats = [Rotation.from_quat(q).as_matrix() for q in RNG.normal(size=(3000, 4))]
    mats += [Rotation.from_euler("xyz", RNG.choice([0.0, np.pi / 2, np.pi, -np.pi / 2], 3))
             .as_matrix() for _ in range(300)]  # equal diagonal entries: scipy's tie-break
    mats += [np.eye(3), np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, -1.0, 1.0]),
             np.eye(3) + 1e-6 * RNG.normal(size=(3, 3))]  # the last one: scipy's SVD path
    for m in mats:
        assert _same(sr.matrix_quat(m), Rotation.from_matrix(m).as_quat())
    with pytest.raises(ValueError, match="Non-positive determinant"):
        sr.matrix_quat(np.diag([1.0, 1.0, -1.0]))


def test_a_zero_quaternion_is_refused_as_scipy_refuses_it():
    with pytest.raises(ValueError, match="zero norm"):
        sr.unit_quat([0.0, 0.0, 0.0, 0.0])
