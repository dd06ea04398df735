"""Settings of the common tactile sensor model (one GelSight-Mini-like gel per pad).

Units: the gel's image plane is in mm (the literature's unit for gels), forces in N.
Pad frame (harness/kernel/robot.py): x along the finger towards its tip, y across it, z out of
the gel towards the object. Image columns run along +x, rows along +y, so that the
picture is the gel seen from the object's side.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np


@dataclass(frozen=True)
class TactileConfig:
    # The image covers the whole gel face (24 x 18 mm, the collision pad is 23 x 18 mm) at
    # 0.15 mm per pixel: 160 x 120, the low resolution the design names.
    width: int = 160
    height: int = 120
    mm_per_px: float = 0.15
    # Markers: the 9 x 7 grid UniVTAC stores, ~2.4 mm pitch, centred on the gel.
    marker_cols: int = 9
    marker_rows: int = 7
    marker_pitch_mm: float = 2.4
    # Gel mechanics. The force law (peak depth from load) is in gel.py.
    blur_sigma_mm: float = 0.5  # the gel's own smoothing of an indentation
    gel_thickness_mm: float = 4.0
    # Dilation: markers move down the gradient of the depth map blurred at this scale (the
    # gel is nearly incompressible, so pressed material bulges out around the footprint);
    # the gain is mm of marker motion per unit depth slope.
    dilation_sigma_mm: float = 2.0
    dilation_gain_mm: float = 2.0
    # Stick-slip shear spring per contact: tangential stiffness of the gel's surface layer.
    # 8 N/mm puts the saturated shift mu F_n / k_t at ~1-2 mm for 10-20 N grips.
    shear_stiffness: float = 8000.0  # N/m
    # Torsional stiffness = shear_stiffness * this radius^2; the torque limit is
    # mu F_n * torsion_length (harness.kernel.sim.AdapterConfig.pad_torsion_length).
    twist_radius_m: float = 0.005
    torsion_length_m: float = 0.004
    # How far beyond its footprint a contact drags markers (exponential falloff, mm).
    shear_falloff_mm: float = 1.5
    # Markers moving less than this count as inactive (about one pixel).
    active_marker_mm: float = 0.15
    # Coarse grid for markers and descriptors: cheap enough for every decision step.
    coarse_mm_per_px: float = 0.6
    noise_std: float = 0.0  # image noise (0..255 units); off by default and in tests
    marker_noise_px: float = 0.0  # marker tracking noise (pixels); off by default

    def __post_init__(self) -> None:
        for name in ("width", "height", "marker_cols", "marker_rows"):
            if getattr(self, name) < 2:
                raise ValueError(f"tactile {name} must be >= 2, got {getattr(self, name)}")
        for name in ("mm_per_px", "marker_pitch_mm", "blur_sigma_mm", "gel_thickness_mm",
                     "dilation_sigma_mm", "shear_stiffness", "twist_radius_m",
                     "coarse_mm_per_px"):
            if getattr(self, name) <= 0:
                raise ValueError(f"tactile {name} must be > 0, got {getattr(self, name)}")
        for name in ("noise_std", "marker_noise_px"):
            if getattr(self, name) < 0:
                raise ValueError(f"tactile {name} must be >= 0, got {getattr(self, name)}")

    @property
    def field_mm(self) -> tuple[float, float]:
        """Size of the imaged gel (x, y) in mm."""
        return self.width * self.mm_per_px, self.height * self.mm_per_px

    @property
    def twist_stiffness(self) -> float:
        return self.shear_stiffness * self.twist_radius_m ** 2  # N m / rad


@dataclass(frozen=True)
class Grid:
    """Pixel centres of a regular grid over the gel, in the pad frame (mm)."""

    x: np.ndarray  # (W,) mm
    y: np.ndarray  # (H,) mm
    spacing_mm: float

    @staticmethod
    def over_gel(cfg: TactileConfig, spacing_mm: float) -> "Grid":
        fx, fy = cfg.field_mm
        nx, ny = max(2, round(fx / spacing_mm)), max(2, round(fy / spacing_mm))
        x = (np.arange(nx) + 0.5) * (fx / nx) - fx / 2.0
        y = (np.arange(ny) + 0.5) * (fy / ny) - fy / 2.0
        return Grid(x, y, fx / nx)

    @property
    def shape(self) -> tuple[int, int]:
        return len(self.y), len(self.x)

    def points_m(self) -> np.ndarray:
        """(H*W, 2) pixel centres in metres, row-major (read-only, made once per grid)."""
        return self._points_hw.reshape(-1, 2)

    @cached_property
    def _points_hw(self) -> np.ndarray:
        """(H, W, 2) pixel centres in metres; a sub-grid's are a slice of its parent's."""
        xx, yy = np.meshgrid(self.x, self.y)
        points = (np.stack([xx.ravel(), yy.ravel()], axis=1) * 1e-3).reshape(*self.shape, 2)
        points.setflags(write=False)
        return points

    def window(self, lo_mm: np.ndarray, hi_mm: np.ndarray) -> tuple[slice, slice]:
        """(rows, cols) slices of the pixels whose centres lie in [lo, hi] (x, y in mm)."""
        cols = np.flatnonzero((self.x >= lo_mm[0]) & (self.x <= hi_mm[0]))
        rows = np.flatnonzero((self.y >= lo_mm[1]) & (self.y <= hi_mm[1]))
        if not len(cols) or not len(rows):
            return slice(0, 0), slice(0, 0)
        return slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1)

    def sub(self, rows: slice, cols: slice) -> "Grid":
        grid = Grid(self.x[cols], self.y[rows], self.spacing_mm)
        grid.__dict__["_points_hw"] = self._points_hw[rows, cols]  # the same numbers, sliced
        return grid

    def index_of(self, xy_mm: np.ndarray) -> np.ndarray:
        """Fractional (row, col) indices of points given in mm, for interpolation."""
        xy = np.atleast_2d(xy_mm)
        col = (xy[:, 0] - self.x[0]) / self.spacing_mm
        row = (xy[:, 1] - self.y[0]) / self.spacing_mm
        return np.stack([row, col])


@lru_cache(maxsize=8)  # read several times per pad and step
def marker_reference_mm(cfg: TactileConfig) -> np.ndarray:
    """(63, 2) marker rest positions (x, y) in mm, row-major over the 7 rows of 9
    (read-only: shared by every reading)."""
    xs = (np.arange(cfg.marker_cols) - (cfg.marker_cols - 1) / 2.0) * cfg.marker_pitch_mm
    ys = (np.arange(cfg.marker_rows) - (cfg.marker_rows - 1) / 2.0) * cfg.marker_pitch_mm
    xx, yy = np.meshgrid(xs, ys)
    ref = np.stack([xx.ravel(), yy.ravel()], axis=1)
    ref.setflags(write=False)
    return ref


def mm_to_px(cfg: TactileConfig, xy_mm: np.ndarray) -> np.ndarray:
    """Pad-frame mm to image pixel (u, v) coordinates (pixel centres at integers)."""
    u = xy_mm[..., 0] / cfg.mm_per_px + (cfg.width - 1) / 2.0
    v = xy_mm[..., 1] / cfg.mm_per_px + (cfg.height - 1) / 2.0
    return np.stack([u, v], axis=-1)
