"""The tactile RGB image: the pressed gel surface lit by three coloured lights (Phong
diffuse + specular), over the no-contact background, with the markers drawn where they are.

A flat gel gives exactly the reference image, because the image is the reference plus
the change each light sees between the pressed and the flat surface normal.
"""

from __future__ import annotations

from functools import lru_cache

import cv2
import numpy as np

from harness.tactile.settings import TactileConfig, mm_to_px

# Red, green and blue LEDs around the gel, 120 degrees apart, low over its surface (as in
# GelSight Mini); elevation above the gel plane.
LIGHT_AZIMUTHS_DEG = (90.0, 210.0, 330.0)
LIGHT_ELEVATION_DEG = 35.0
DIFFUSE_GAIN = 170.0  # intensity units per unit change of n . L
SPECULAR_GAIN = 40.0
SHININESS = 8.0
MARKER_RADIUS_MM = 0.35
MARKER_COLOUR = (25.0, 25.0, 25.0)
_SHIFT = 4  # sub-pixel bits for cv2 drawing


def _lights() -> np.ndarray:
    el = np.deg2rad(LIGHT_ELEVATION_DEG)
    az = np.deg2rad(np.asarray(LIGHT_AZIMUTHS_DEG))
    return np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az),
                     np.full(3, np.sin(el))], axis=1)


_LIGHTS = _lights()
_LIGHTS.setflags(write=False)


def _phong(normals: np.ndarray) -> np.ndarray:
    """(..., 3) per-light intensity for unit normals (..., 3); viewer along +z."""
    lights = _LIGHTS.astype(normals.dtype)
    ndotl = normals @ lights.T
    reflect_z = 2.0 * ndotl * normals[..., 2:3] - lights[:, 2]
    spec = np.clip(reflect_z, 0.0, None) ** SHININESS
    return DIFFUSE_GAIN * np.clip(ndotl, 0.0, None) + SPECULAR_GAIN * spec


_FLAT = _phong(np.array([0.0, 0.0, 1.0]))  # what each light gives the unpressed gel


@lru_cache(maxsize=8)
def _background(cfg: TactileConfig) -> np.ndarray:
    """The unlit look of the gel: each LED brightens its own side a little."""
    h, w = cfg.height, cfg.width
    u = (np.arange(w) - (w - 1) / 2.0) / w
    v = (np.arange(h) - (h - 1) / 2.0) / h
    uu, vv = np.meshgrid(u, v)
    az = np.deg2rad(np.asarray(LIGHT_AZIMUTHS_DEG))
    side = uu[..., None] * np.cos(az) + vv[..., None] * np.sin(az)
    return (40.0 + 30.0 * side + _FLAT).astype(np.float32)


def normals_from_depth(depth_mm: np.ndarray, mm_per_px: float) -> np.ndarray:
    """Unit normals of the pressed gel surface z = -depth (pointing out of the gel)."""
    gy, gx = np.gradient(depth_mm, mm_per_px)
    n = np.stack([gx, gy, np.ones_like(gx)], axis=-1)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def draw_markers(img: np.ndarray, cfg: TactileConfig, xy_mm: np.ndarray) -> None:
    radius = int(round(MARKER_RADIUS_MM / cfg.mm_per_px * (1 << _SHIFT)))
    # np.rint rounds half to even, as round() does: the same centres, rounded at once
    centres = np.rint(mm_to_px(cfg, xy_mm) * (1 << _SHIFT)).astype(int).tolist()
    for u, v in centres:
        cv2.circle(img, (u, v), radius, MARKER_COLOUR, -1, cv2.LINE_AA, _SHIFT)


def shade(cfg: TactileConfig, depth_mm: np.ndarray, markers_mm: np.ndarray,
          noise: np.random.Generator | None = None) -> np.ndarray:
    """(H, W, 3) uint8 RGB of a gel pressed to depth_mm (H, W), markers at markers_mm."""
    img = _background(cfg).copy()
    rows, cols = np.nonzero(depth_mm)
    if len(rows):  # shade only the pressed box (and a pixel round it): flat gel adds nothing
        r0, r1 = max(rows.min() - 1, 0), rows.max() + 2
        c0, c1 = max(cols.min() - 1, 0), cols.max() + 2
        normals = normals_from_depth(depth_mm[r0:r1, c0:c1].astype(np.float32), cfg.mm_per_px)
        img[r0:r1, c0:c1] += _phong(normals) - _FLAT.astype(np.float32)
    draw_markers(img, cfg, markers_mm)
    if noise is not None and cfg.noise_std > 0:
        img += noise.normal(0.0, cfg.noise_std, img.shape).astype(np.float32)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)
