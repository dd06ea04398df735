"""How far an object's surface stands off the gel at every pixel: rays cast from the gel
plane along the pad normal into the object's primitives.

Analytic ray/primitive intersection in NumPy (no renderer): box by slabs, sphere and
cylinder by quadratics, capsule as cylinder plus two spheres. The object's pose comes from
the simulator; its shapes from the scene description, so the footprint of a can, an edge
or a corner is the same in every engine whatever contact points the engine reports.
"""

from __future__ import annotations

import numpy as np

from harness.kernel.geometry import Pose
from harness.kernel.scene import Box, Capsule, Cylinder, Shape, Sphere

RAY_START = -0.02  # m below the gel surface: rays start behind any penetration
_EPS = 1e-12


def _entry_box(o: np.ndarray, d: np.ndarray, h: np.ndarray) -> np.ndarray:
    t_near = np.full(len(o), -np.inf)
    t_far = np.full(len(o), np.inf)
    for i in range(3):
        if abs(d[i]) < _EPS:
            outside = np.abs(o[:, i]) > h[i]
            t_near[outside] = np.inf
            continue
        t1, t2 = (-h[i] - o[:, i]) / d[i], (h[i] - o[:, i]) / d[i]
        t_near = np.maximum(t_near, np.minimum(t1, t2))
        t_far = np.minimum(t_far, np.maximum(t1, t2))
    return np.where(t_near <= t_far, t_near, np.inf)


def _entry_sphere(o: np.ndarray, d: np.ndarray, r: float) -> np.ndarray:
    b = o @ d
    c = np.einsum("ij,ij->i", o, o) - r * r
    disc = b * b - c
    t = -b - np.sqrt(np.maximum(disc, 0.0))
    return np.where(disc >= 0, t, np.inf)


def _entry_cylinder(o: np.ndarray, d: np.ndarray, r: float, half: float) -> np.ndarray:
    a = d[0] ** 2 + d[1] ** 2
    c = o[:, 0] ** 2 + o[:, 1] ** 2 - r * r
    if a < _EPS:  # ray parallel to the axis: inside the circle or never
        t_in = np.where(c <= 0, -np.inf, np.inf)
        t_out = np.where(c <= 0, np.inf, -np.inf)
    else:
        b = o[:, 0] * d[0] + o[:, 1] * d[1]
        disc = b * b - a * c
        sq = np.sqrt(np.maximum(disc, 0.0))
        t_in = np.where(disc >= 0, (-b - sq) / a, np.inf)
        t_out = np.where(disc >= 0, (-b + sq) / a, -np.inf)
    if abs(d[2]) < _EPS:
        inside = np.abs(o[:, 2]) <= half
        z_in, z_out = np.where(inside, -np.inf, np.inf), np.where(inside, np.inf, -np.inf)
    else:
        t1, t2 = (-half - o[:, 2]) / d[2], (half - o[:, 2]) / d[2]
        z_in, z_out = np.minimum(t1, t2), np.maximum(t1, t2)
    entry, leave = np.maximum(t_in, z_in), np.minimum(t_out, z_out)
    return np.where(entry <= leave, entry, np.inf)


def _entry(shape: Shape, o: np.ndarray, d: np.ndarray) -> np.ndarray | None:
    g = shape.geometry
    if isinstance(g, Box):
        return _entry_box(o, d, np.asarray(g.half_extents, dtype=float))
    if isinstance(g, Sphere):
        return _entry_sphere(o, d, g.radius)
    if isinstance(g, Cylinder):
        return _entry_cylinder(o, d, g.radius, g.length / 2.0)
    if isinstance(g, Capsule):
        half = g.length / 2.0
        parts = [_entry_cylinder(o, d, g.radius, half),
                 _entry_sphere(o - [0.0, 0.0, half], d, g.radius),
                 _entry_sphere(o + [0.0, 0.0, half], d, g.radius)]
        return np.minimum.reduce(parts)
    return None  # meshes: the caller falls back to the engine's contact points


def surface_height(shapes: tuple[Shape, ...], object_pose: Pose, pixels_m: np.ndarray,
                   with_hits: bool = True) -> tuple[np.ndarray, np.ndarray | None] | None:
    """Height (m, along the pad normal) of the object's near surface above each pixel,
    +inf where the ray misses, and the hit points in the object's frame (for texture; None
    unless with_hits). None if a shape has no analytic form."""
    n = len(pixels_m)
    origins = np.column_stack([pixels_m, np.full(n, RAY_START)])
    best = np.full(n, np.inf)
    hits = np.zeros((n, 3)) if with_hits else None
    for shape in shapes:
        in_pad = object_pose * shape.local_pose
        inv = in_pad.inv()
        o = inv.apply(origins)
        d = inv.rotate(np.array([0.0, 0.0, 1.0]))
        t = _entry(shape, o, d)
        if t is None:
            return None
        closer = t < best
        best[closer] = t[closer]
        if hits is not None:
            hits[closer] = shape.local_pose.apply(o[closer] + t[closer, None] * d)
    return best + RAY_START, hits
