"""The tactile RGB image: the pressed gel surface lit by three coloured lights (Phong
diffuse + specular), over the no-contact background, with the markers drawn where they are.

A flat gel gives exactly the reference image, because the image is the reference plus
the change each light sees between the pressed and the flat surface normal.
"""

from __future__ import annotations

from functools import lru_cache

import cv2
import numpy as np

from harness.tactile import kernels
from harness.tactile.settings import TactileConfig, mm_to_px

# Red, green and blue LEDs around the gel, 120 degrees apart, low over its surface (as in
# GelSight Mini); elevation above the gel plane.
LIGHT_AZIMUTHS_DEG = (90.0, 210.0, 330.0)
LIGHT_ELEVATION_DEG = 35.0
DIFFUSE_GAIN = 170.0  # intensity units per unit change of n . L
SPECULAR_GAIN = 40.0
SHININESS = 8  # an integer: the power is a few multiplications, not pow()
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


@lru_cache(maxsize=8)
def _background(cfg: TactileConfig) -> np.ndarray:
    """The unlit look of the gel: each LED brightens its own side a little."""
    h, w = cfg.height, cfg.width
    u = (np.arange(w) - (w - 1) / 2.0) / w
    v = (np.arange(h) - (h - 1) / 2.0) / h
    uu, vv = np.meshgrid(u, v)
    az = np.deg2rad(np.asarray(LIGHT_AZIMUTHS_DEG))
    side = uu[..., None] * np.cos(az) + vv[..., None] * np.sin(az)
    flat = [kernels.phong(0.0, 0.0, 1.0, *light, DIFFUSE_GAIN, SPECULAR_GAIN, SHININESS)
            for light in _LIGHTS.tolist()]  # what each light gives the unpressed gel
    return (40.0 + 30.0 * side + np.array(flat)).astype(np.float32)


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
    kernels.shade_pressed(depth_mm, cfg.mm_per_px, _LIGHTS, DIFFUSE_GAIN, SPECULAR_GAIN,
                          SHININESS, img)
    draw_markers(img, cfg, markers_mm)
    if noise is not None and cfg.noise_std > 0:
        img += noise.normal(0.0, cfg.noise_std, img.shape).astype(np.float32)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)
