"""How far an object's surface stands off the gel at every pixel: rays cast from the gel
plane along the pad normal into the object's primitives.

Analytic ray/primitive intersection (no renderer): box by slabs, sphere and cylinder by
quadratics, capsule as cylinder plus two spheres, in the compiled loop `kernels.cast`. The
object's pose comes from the simulator; its shapes from the scene description, so the
footprint of a can, an edge or a corner is the same in every engine whatever contact
points the engine reports.
"""

from __future__ import annotations

import numpy as np

from harness.kernel.geometry import Pose, quat_to_matrix
from harness.kernel.scene import Box, Capsule, Cylinder, Shape, Sphere
from harness.tactile import kernels
from harness.tactile.settings import Grid

RAY_START = -0.02  # m below the gel surface: rays start behind any penetration
_NO_HITS = np.zeros((0, 3))


def _kind(shape: Shape) -> tuple[int, np.ndarray] | None:
    """The kernel's shape kind and dimensions (m); None for a shape with no analytic form."""
    g = shape.geometry
    if isinstance(g, Box):
        return kernels.BOX, np.asarray(g.half_extents, dtype=float)
    if isinstance(g, Sphere):
        return kernels.SPHERE, np.array([g.radius])
    if isinstance(g, Cylinder):
        return kernels.CYLINDER, np.array([g.radius, g.length / 2.0])
    if isinstance(g, Capsule):
        return kernels.CAPSULE, np.array([g.radius, g.length / 2.0])
    return None  # meshes: the caller falls back to the engine's contact points


def surface_height(shapes: tuple[Shape, ...], object_pose: Pose, grid: Grid,
                   with_hits: bool = True) -> tuple[np.ndarray, np.ndarray | None] | None:
    """Height (m, along the pad normal) of the object's near surface above each pixel of
    grid (row-major), +inf where the ray misses, and the hit points in the object's frame
    (for texture; None unless with_hits). None if a shape has no analytic form."""
    kinds = [_kind(shape) for shape in shapes]
    if any(k is None for k in kinds):
        return None
    xs, ys = grid.x * 1e-3, grid.y * 1e-3
    best = np.full(len(xs) * len(ys), np.inf)
    hits = np.zeros((len(best), 3)) if with_hits else None
    for shape, (kind, dims) in zip(shapes, kinds):
        into_shape = (object_pose * shape.local_pose).inv()  # pad frame -> shape frame
        local = shape.local_pose
        kernels.cast(kind, dims, quat_to_matrix(into_shape.q), into_shape.p, xs, ys,
                     RAY_START, best, _NO_HITS if hits is None else hits,
                     quat_to_matrix(local.q), local.p)
    return best + RAY_START, hits
