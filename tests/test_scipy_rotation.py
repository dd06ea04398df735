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


def test_a_zero_quaternion_is_refused_as_scipy_refuses_it():
    with pytest.raises(ValueError, match="zero norm"):
        sr.unit_quat([0.0, 0.0, 0.0, 0.0])
