"""The compiled tactile loops against the library routines they replace: OpenCV's Gaussian
blur, scipy's exact distance transform and linear sampling, numpy's gradient and least
squares. They agree to rounding (the loops add in their own order), on random inputs."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from scipy import ndimage

from harness.tactile import kernels
from harness.tactile.descriptors import affine_fit, pad_marker_descriptor
from harness.tactile.settings import TactileConfig, marker_reference_mm

RNG_SEEDS = range(6)


def _patchy(rng: np.random.Generator, shape=(30, 40)) -> np.ndarray:
    """Zeros with a few random boxes of values, some touching the border."""
    img = np.zeros(shape)
    for _ in range(rng.integers(1, 4)):
        r, c = rng.integers(0, shape[0]), rng.integers(0, shape[1])
        img[r:r + rng.integers(1, 12), c:c + rng.integers(1, 12)] = rng.random()
    return img


@pytest.mark.parametrize("seed", RNG_SEEDS)
@pytest.mark.parametrize("sigma", [0.8333, 3.3333])
@pytest.mark.parametrize("replicate", [True, False])
def test_blur_is_opencvs(seed, sigma, replicate):
    img = _patchy(np.random.default_rng(seed))
    border = cv2.BORDER_REPLICATE if replicate else cv2.BORDER_CONSTANT
    expected = cv2.GaussianBlur(img, (0, 0), sigma, borderType=border)
    np.testing.assert_allclose(kernels.gaussian_blur(img, sigma, replicate), expected,
                               rtol=0, atol=1e-14)


def test_blur_of_nothing_is_exactly_nothing():
    assert not kernels.gaussian_blur(np.zeros((30, 40)), 3.3, True).any()


def _sample_points(rng: np.random.Generator, shape, n=63) -> tuple[np.ndarray, np.ndarray]:
    # some beyond the grid: sampling clamps to the edge, as mode="nearest"
    return rng.uniform(-1.5, shape[0] + 0.5, n), rng.uniform(-1.5, shape[1] + 0.5, n)


@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_footprint_distance_is_the_exact_distance_transform(seed):
    rng = np.random.default_rng(seed)
    mask = _patchy(rng) > 0
    rows, cols = _sample_points(rng, mask.shape)
    expected = ndimage.map_coordinates(ndimage.distance_transform_edt(~mask),
                                       np.stack([rows, cols]), order=1, mode="nearest")
    np.testing.assert_allclose(kernels.footprint_distance_at(mask, rows, cols), expected,
                               rtol=0, atol=1e-12)


@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_slope_is_numpys_gradient_sampled(seed):
    rng = np.random.default_rng(seed)
    field = rng.random((30, 40))
    rows, cols = _sample_points(rng, field.shape)
    gy, gx = np.gradient(field, 0.6)
    expected = np.stack([ndimage.map_coordinates(g, np.stack([rows, cols]), order=1,
                                                 mode="nearest") for g in (gx, gy)], axis=1)
    np.testing.assert_allclose(kernels.slope_at(field, rows, cols, 0.6), expected,
                               rtol=0, atol=1e-12)


@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_marker_descriptor_fit_is_least_squares(seed):
    cfg = TactileConfig()
    ref = marker_reference_mm(cfg)
    rng = np.random.default_rng(seed)
    motion = rng.normal(0, 0.3, ref.shape) + (ref - ref.mean(axis=0)) * rng.normal(0, 0.1)
    out = pad_marker_descriptor(motion, cfg)
    a = affine_fit(ref, motion)
    np.testing.assert_allclose(out[4:6], [a[0, 0] + a[1, 1], a[1, 0] - a[0, 1]], atol=1e-12)
    mag = np.linalg.norm(motion, axis=1)
    np.testing.assert_allclose(out[[0, 1, 2, 3, 6]],
                               [motion[:, 0].mean(), motion[:, 1].mean(), mag.mean(),
                                mag.max(), np.mean(mag > cfg.active_marker_mm)], atol=1e-12)


def test_marker_descriptor_on_one_line_of_markers_takes_the_minimum_norm_fit():
    """Moving markers on one row: the 2 x 2 fit is singular; lstsq's answer is kept."""
    cfg = TactileConfig()
    ref = marker_reference_mm(cfg)
    motion = np.zeros_like(ref)
    row = np.isclose(ref[:, 1], ref[0, 1])
    motion[row, 0] = 0.1 * ref[row, 0]
    assert not kernels.marker_descriptor(ref, motion, cfg.active_marker_mm)[1]
    a = affine_fit(ref, motion)
    np.testing.assert_allclose(pad_marker_descriptor(motion, cfg)[4:6],
                               [a[0, 0] + a[1, 1], a[1, 0] - a[0, 1]], atol=1e-12)


def _capsule_height(x: np.ndarray, y: np.ndarray, zc: float, r: float, half: float):
    """A capsule lying along the pad's x at height zc: its near surface's height."""
    along = np.clip(x, -half, half)  # nearest point of its axis segment
    rho2 = (x - along) ** 2 + y ** 2
    return np.where(rho2 <= r * r, zc - np.sqrt(np.maximum(r * r - rho2, 0.0)), np.inf)


@pytest.mark.parametrize("kind", ["sphere", "capsule", "box"])
def test_rays_find_the_primitives_near_surface(kind):
    from harness.kernel.geometry import Pose
    from harness.kernel.scene import Box, Capsule, Shape, Sphere
    from harness.tactile.raycast import surface_height
    from harness.tactile.settings import Grid

    grid = Grid.over_gel(TactileConfig(), 0.6)
    x, y = np.meshgrid(grid.x * 1e-3, grid.y * 1e-3)
    zc, r, half = 0.004, 0.005, 0.006
    if kind == "sphere":
        shape, expected = Shape(Sphere(r)), _capsule_height(x, y, zc, r, 0.0)
    elif kind == "capsule":  # its axis (local z) turned onto the pad's x
        shape = Shape(Capsule(r, 2 * half), Pose.from_euler([0, 0, 0], [0, np.pi / 2, 0]))
        expected = _capsule_height(x, y, zc, r, half)
    else:  # a box turned 30 degrees about the pad normal: its flat face, on its footprint
        shape = Shape(Box((0.004, 0.002, 0.003)))
        expected = None
    pose = Pose([0.0, 0.0, zc]) if kind != "box" else Pose.from_euler([0, 0, zc], [0, 0, 0.5])
    height, _ = surface_height((shape,), pose, grid, with_hits=False)
    height = height.reshape(grid.shape)
    if expected is None:
        inside = (np.abs(np.cos(0.5) * x + np.sin(0.5) * y) < 0.0039) & (
            np.abs(-np.sin(0.5) * x + np.cos(0.5) * y) < 0.0019)
        assert inside.any() and np.allclose(height[inside], zc - 0.003, atol=1e-12)
        assert np.isinf(height[~inside & ((np.abs(x) > 0.006) | (np.abs(y) > 0.006))]).all()
    else:
        hit = np.isfinite(expected)
        assert hit.any() and (np.isfinite(height) == hit).all()
        np.testing.assert_allclose(height[hit], expected[hit], atol=1e-12)
