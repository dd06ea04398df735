"""The two tactile vectors the policies read (docs/design.md, "The tactile model").

- m: marker-derived contact descriptor (decides whether/which residual): per pad the mean
  displacement, mean and max magnitude, divergence (normal load), curl (twist) and the
  fraction of active markers; then the bilateral difference.
- z: bilateral tactile-image summary (scales the residual): per pad the per-channel mean
  and spread of (image - reference), contact-area fraction, intensity-weighted centroid
  and second moments, and the per-channel temporal difference to the previous frame;
  then the bilateral difference.

Both are in physical or normalised units (mm, fractions of the gel), not pixels, so they do
not change with the image resolution. The right pad is mirrored into the left pad's frame
first (its y axis points the other way), so a symmetric grasp gives a zero difference and a
rigid motion of the held object reads the same on both pads.
"""

from __future__ import annotations

from functools import lru_cache

import cv2
import numpy as np

from harness.tactile import kernels
from harness.tactile.settings import TactileConfig, marker_reference_mm

PAD_M_NAMES = ("mean_dx", "mean_dy", "mean_mag", "max_mag", "divergence", "curl", "active")
PAD_Z_NAMES = ("mean_r", "mean_g", "mean_b", "std_r", "std_g", "std_b", "area", "cx", "cy",
               "mxx", "myy", "mxy", "dt_r", "dt_g", "dt_b")
CONTACT_INTENSITY = 0.04  # |image - reference| summed over channels (0..3) counting as contact


def bilateral_names(pad_names: tuple[str, ...]) -> list[str]:
    return ([f"left/{n}" for n in pad_names] + [f"right/{n}" for n in pad_names]
            + [f"diff/{n}" for n in pad_names])


M_NAMES = bilateral_names(PAD_M_NAMES)
Z_NAMES = bilateral_names(PAD_Z_NAMES)


def mirror_markers(motion_mm: np.ndarray, cfg: TactileConfig) -> np.ndarray:
    """A right pad's (63, 2) marker field seen in the left pad's frame (y -> -y)."""
    grid = motion_mm.reshape(cfg.marker_rows, cfg.marker_cols, 2)[::-1] * np.array([1.0, -1.0])
    return grid.reshape(-1, 2)


def affine_fit(ref_mm: np.ndarray, motion_mm: np.ndarray) -> np.ndarray:
    """The 2x2 gradient A of motion ~ A (x - c) + b, fitted with weights |motion| so the
    moving markers, not the still ones far from the contact, decide it. The mean
    divergence over the whole grid would not do: by the divergence theorem it is only the
    flux through the grid's border, ~0 for a press in the middle of the gel."""
    w = np.linalg.norm(motion_mm, axis=1)
    if w.sum() <= 1e-12:
        return np.zeros((2, 2))
    c = (w @ ref_mm) / w.sum()
    x = np.column_stack([ref_mm - c, np.ones(len(ref_mm))]) * np.sqrt(w)[:, None]
    coef, *_ = np.linalg.lstsq(x, motion_mm * np.sqrt(w)[:, None], rcond=None)
    return coef[:2].T  # rows: d(motion_x), d(motion_y); columns: d/dx, d/dy


def pad_marker_descriptor(motion_mm: np.ndarray, cfg: TactileConfig) -> np.ndarray:
    """(7,) mean dx, dy (mm), mean and max |motion| (mm), divergence and curl of the
    motion's affine fit (1; load and twist), fraction of active markers."""
    ref = marker_reference_mm(cfg)
    out, well_posed = kernels.marker_descriptor(ref, motion_mm, cfg.active_marker_mm)
    if not well_posed:  # the moving markers lie on a line: least squares' minimum norm fit
        a = affine_fit(ref, motion_mm)
        out[4:6] = a[0, 0] + a[1, 1], a[1, 0] - a[0, 1]
    return out


@lru_cache(maxsize=4)
def _pixel_coordinates(h: int, w: int) -> tuple[np.ndarray, np.ndarray]:
    """Pixel centres scaled so the gel's length spans -1..1 (same scale across)."""
    x = (np.arange(w, dtype=np.float32) - (w - 1) / 2.0) / (w / 2.0)
    y = (np.arange(h, dtype=np.float32) - (h - 1) / 2.0) / (w / 2.0)
    return x, y


def pad_image_summary(img: np.ndarray, ref: np.ndarray, prev: np.ndarray) -> np.ndarray:
    """(15,) statistics of one pad's image against its reference and previous frame."""
    diff = cv2.subtract(img.astype(np.float32), ref) * np.float32(1.0 / 255.0)
    mean, std = (v.ravel() for v in cv2.meanStdDev(diff))
    intensity = cv2.transform(np.abs(diff), np.ones((1, 3), np.float32))  # channel sum
    mass = float(intensity.sum())
    moments = np.zeros(5)
    if mass > 0:
        x, y = _pixel_coordinates(*intensity.shape)
        px, py = intensity.sum(axis=0) / mass, intensity.sum(axis=1) / mass  # marginals
        cx, cy = float(px @ x), float(py @ y)
        dx, dy = x - cx, y - cy
        mxy = float(dy @ intensity @ dx) / mass
        moments[:] = cx, cy, float(px @ dx ** 2), float(py @ dy ** 2), mxy
    dt = np.asarray(cv2.mean(cv2.absdiff(img, prev))[:3]) / 255.0
    return np.concatenate([mean, std, [float(np.mean(intensity > CONTACT_INTENSITY))],
                           moments, dt])


def bilateral(left: np.ndarray, right_mirrored: np.ndarray) -> np.ndarray:
    return np.concatenate([left, right_mirrored, left - right_mirrored])
