"""The gel's press-depth map (mm) from a pad's contact patches.

The calibrated force law (gel.py) sets how deep the load presses at the deepest point;
the object's shape sets where else the gel is pressed: depth(x, y) = peak - (how far the
object's surface, with its tactile texture, stands off the gel there than at its nearest
point), clipped at 0, blurred by the gel, clipped to the gel thickness. Engines differ in
how deep they let bodies interpenetrate; only relative heights are used, so they agree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harness.kernel.scene import Scene, Shape, TactileTexture
from harness.kernel.types import ContactPatch
from harness.tactile import kernels
from harness.tactile.gel import press_depth_mm
from harness.tactile.raycast import surface_height
from harness.tactile.settings import Grid, TactileConfig

# Without the body's shape (a mesh, the robot itself): each contact point presses like a
# sphere of this radius, about a fingertip-sized feature.
FALLBACK_RADIUS_M = 0.004


@dataclass(frozen=True)
class Surface:
    """What the tactile model knows of a body: shapes, texture and friction."""

    shapes: tuple[Shape, ...]
    texture: TactileTexture | None
    friction: float


def surfaces_of(scene: Scene) -> dict[str, Surface]:
    """Every touchable body of a scene by the name contacts report (links: art/link)."""
    out = {b.name: Surface(b.shapes, b.texture, b.friction) for b in scene.bodies}
    for art in scene.articulations:
        out[art.name] = Surface(art.base_shapes, None, art.friction)
        for link in art.links:
            out[f"{art.name}/{link.name}"] = Surface(link.shapes, link.texture,
                                                      link.contact_friction)
    return out


def has_relief(texture: TactileTexture | None) -> bool:
    return not (texture is None or texture.kind == "smooth" or texture.amplitude_mm <= 0)


def texture_relief_mm(texture: TactileTexture | None, points_obj_m: np.ndarray) -> np.ndarray:
    """Height (mm, towards the gel) the texture adds at surface points in the object's frame.
    Ridges run around the body's local z axis (rings on a can); bumps form a 3D lattice."""
    if not has_relief(texture):
        return np.zeros(len(points_obj_m))
    k = 2.0 * np.pi / (texture.pitch_mm * 1e-3)
    if texture.kind == "ridges":
        return texture.amplitude_mm * 0.5 * (1.0 + np.cos(k * points_obj_m[:, 2]))
    if texture.kind == "bumps":
        c = 0.5 * (1.0 + np.cos(k * points_obj_m))
        return texture.amplitude_mm * c[:, 0] * c[:, 1] * c[:, 2]
    raise ValueError(f"unknown texture kind {texture.kind!r}; valid: smooth, ridges, bumps")


def _height_from_points(patch: ContactPatch, pixels_m: np.ndarray) -> np.ndarray:
    r = FALLBACK_RADIUS_M
    best = np.full(len(pixels_m), np.inf)
    for pt in np.atleast_2d(patch.points):
        rho2 = np.sum((pixels_m - pt[:2]) ** 2, axis=1)
        h = pt[2] + r - np.sqrt(np.maximum(r * r - rho2, 0.0))
        best = np.minimum(best, np.where(rho2 < r * r, h, np.inf))
    return best


def surface_standoff_mm(patch: ContactPatch, surface: Surface | None,
                        grid: Grid) -> np.ndarray:
    """(H, W) mm by which the object's textured surface stands off the gel beyond its
    nearest point over the gel (+inf where nothing is above the pixel)."""
    found = None
    if surface is not None and patch.object_pose is not None:
        # the hit points only matter for a texture's relief (a smooth one adds 0 exactly)
        found = surface_height(surface.shapes, patch.object_pose, grid,
                               with_hits=has_relief(surface.texture))
    if found is None:
        height_mm = _height_from_points(patch, grid.points_m()) * 1e3
    else:
        h, hits = found
        height_mm = h * 1e3
        if hits is not None:
            hit = np.isfinite(h)
            height_mm[hit] -= texture_relief_mm(surface.texture, hits[hit])
    finite = np.isfinite(height_mm)
    if not finite.any():
        return np.full(grid.shape, np.inf)
    return (height_mm - height_mm[finite].min()).reshape(grid.shape)


def footprint_box_mm(depth: np.ndarray, grid: Grid, patch: ContactPatch, margin_mm: float
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) corners in mm of where depth > 0 and of the engine's contact points (which
    a coarse grid can miss under a thin edge), grown by margin."""
    pts = np.atleast_2d(patch.points)[:, :2] * 1e3
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    rows, cols = np.nonzero(depth > 0.0)
    if len(rows):
        lo = np.minimum(lo, [grid.x[cols.min()], grid.y[rows.min()]])
        hi = np.maximum(hi, [grid.x[cols.max()], grid.y[rows.max()]])
    return lo - margin_mm, hi + margin_mm


def patch_depths(patches: list[ContactPatch], surfaces: dict[str, Surface], grid: Grid,
                 within: list[tuple[np.ndarray, np.ndarray]] | None = None
                 ) -> list[np.ndarray]:
    """Per patch, the (H, W) indentation in mm before the gel's blur (0 off its footprint).
    `within` limits each patch to a box (lo, hi) in mm, e.g. its footprint found on a coarse
    grid, so the fine image casts rays only where the gel can be pressed."""
    out = []
    for k, patch in enumerate(patches):
        depth = np.zeros(grid.shape)
        peak = float(press_depth_mm(patch.normal_force))
        box = within[k] if within is not None else (np.full(2, -np.inf), np.full(2, np.inf))
        if peak > 0.0:
            rows, cols = grid.window(*box)
            if rows.stop > rows.start and cols.stop > cols.start:
                standoff = surface_standoff_mm(patch, surfaces.get(patch.body),
                                               grid.sub(rows, cols))
                depth[rows, cols] = np.clip(peak - standoff, 0.0, None)
        out.append(depth)
    return out


def gel_depth(per_patch: list[np.ndarray], grid: Grid, cfg: TactileConfig) -> np.ndarray:
    """(H, W) gel press depth in mm; exactly 0 where nothing presses."""
    depth = np.zeros(grid.shape)
    for d in per_patch:
        depth = np.maximum(depth, d)
    if not depth.any():
        return depth
    depth = kernels.gaussian_blur(depth, cfg.blur_sigma_mm / grid.spacing_mm, True)
    depth[depth < 1e-6] = 0.0  # the blur's far tails are numerical dust, not contact
    return np.minimum(depth, cfg.gel_thickness_mm)
