"""Marker motion (FOTS-style): dilation from the pressed depth plus each contact's
stick-slip shift and twist, spread over its footprint and decaying beyond it."""

from __future__ import annotations

import numpy as np

from harness.kernel.types import ContactPatch
from harness.tactile import kernels
from harness.tactile.settings import Grid, TactileConfig, marker_reference_mm, mm_to_px
from harness.tactile.shear import Spring


def dilation_mm(depth: np.ndarray, grid: Grid, cfg: TactileConfig,
                at: np.ndarray) -> np.ndarray:
    """(N, 2) outward motion at the grid's fractional (rows, cols) `at`: down the slope of
    the depth blurred at the bulge's scale."""
    if not depth.any():
        return np.zeros((at.shape[1], 2))
    # Zero border: the gel beyond the imaged face is unpressed, so a press at the border
    # still pushes markers inwards-to-outwards correctly.
    blurred = kernels.gaussian_blur(depth, cfg.dilation_sigma_mm / grid.spacing_mm, False)
    return -cfg.dilation_gain_mm * kernels.slope_at(blurred, at[0], at[1], grid.spacing_mm)


def footprint_weight(per_patch_depth: np.ndarray, patch: ContactPatch, grid: Grid,
                     cfg: TactileConfig, xy_mm: np.ndarray, at: np.ndarray) -> np.ndarray:
    """1 on the contact's footprint, decaying exponentially with distance beyond it (points
    xy_mm, at the grid's fractional (rows, cols) `at`)."""
    mask = per_patch_depth > 0.0
    if mask.any():
        d = kernels.footprint_distance_at(mask, at[0], at[1]) * grid.spacing_mm
    else:  # footprint off the imaged gel: distance from the contact centroid
        d = np.linalg.norm(xy_mm - patch.centroid[:2] * 1e3, axis=1)
    return np.exp(-d / cfg.shear_falloff_mm)


def marker_motion_mm(depth: np.ndarray, per_patch: list[np.ndarray],
                     patches: list[ContactPatch], springs: dict[str, Spring], grid: Grid,
                     cfg: TactileConfig) -> np.ndarray:
    """(63, 2) marker displacement in mm from the rest grid."""
    ref = marker_reference_mm(cfg)
    at = grid.index_of(ref)
    motion = dilation_mm(depth, grid, cfg, at)
    for patch, d in zip(patches, per_patch):
        spring = springs.get(patch.body)
        if spring is None:
            continue
        w = footprint_weight(d, patch, grid, cfg, ref, at)
        rel = ref - patch.centroid[:2] * 1e3
        c, s = np.cos(spring.twist), np.sin(spring.twist)
        turned = rel @ np.array([[c, s], [-s, c]])  # rows rotated by +twist about z
        motion += w[:, None] * (spring.shift * 1e3 + turned - rel)
    return motion


def marker_array(cfg: TactileConfig, motion_mm: np.ndarray) -> np.ndarray:
    """(2, 63, 2): [reference, current] x markers x (u, v) pixels, as UniVTAC stores them."""
    ref = marker_reference_mm(cfg)
    return np.stack([mm_to_px(cfg, ref), mm_to_px(cfg, ref + motion_mm)])
