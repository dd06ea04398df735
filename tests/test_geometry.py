import numpy as np
import pytest

from harness.kernel.geometry import Pose, apply_delta_rotation, pose_error, rotation_delta


def test_compose_and_invert():
    a = Pose.from_euler([0.1, -0.2, 0.3], [0.3, -0.5, 1.0])
    b = Pose.from_euler([0.5, 0.0, -0.1], [-1.0, 0.2, 0.1])
    ident = a * a.inv()
    np.testing.assert_allclose(ident.p, 0, atol=1e-12)
    assert pose_error(a * b, Pose(a.apply(b.p), (a * b).q))[0] < 1e-12
    np.testing.assert_allclose(a.inv().apply(a.apply([1.0, 2.0, 3.0])), [1, 2, 3], atol=1e-12)


def test_delta_rotation_round_trip():
    q = Pose.from_euler([0, 0, 0], [0.2, 0.4, -0.3]).q
    d = np.array([0.05, -0.1, 0.15])
    np.testing.assert_allclose(rotation_delta(q, apply_delta_rotation(q, d)), d, atol=1e-12)


def test_bad_quaternions_are_refused():
    with pytest.raises(ValueError):
        Pose([0, 0, 0], [0, 0, 0, 0])
    with pytest.raises(ValueError):
        Pose([0, 0], [0, 0, 0, 1])
