"""Simulator-agnostic scene descriptions.

Tasks describe what is in the world with these dataclasses; every adapter builds the same
description in its own engine. Nothing here imports a simulator. The robot (a fixed Franka
Panda whose two finger pads are the tactile sensors) is implied: every adapter adds it.
Units: metres, kilograms, radians. The table top is the plane z = 0 (tasks add the table).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from harness.kernel.geometry import Pose


@dataclass(frozen=True)
class Box:
    half_extents: tuple[float, float, float]


@dataclass(frozen=True)
class Cylinder:
    """Axis along the body's local z."""

    radius: float
    length: float


@dataclass(frozen=True)
class Capsule:
    """Axis along local z; length is the cylindrical part, without the caps."""

    radius: float
    length: float


@dataclass(frozen=True)
class Sphere:
    radius: float


@dataclass(frozen=True)
class Mesh:
    """A mesh file the project ships or generates (never one fetched at run time)."""

    path: str
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)


Geometry = Box | Cylinder | Capsule | Sphere | Mesh


def volume(g: Geometry) -> float:
    """Volume (m^3) of a primitive; meshes count as 1 (their centroid is their origin)."""
    import math

    if isinstance(g, Box):
        return 8.0 * g.half_extents[0] * g.half_extents[1] * g.half_extents[2]
    if isinstance(g, Cylinder):
        return math.pi * g.radius ** 2 * g.length
    if isinstance(g, Capsule):
        return math.pi * g.radius ** 2 * g.length + 4.0 / 3.0 * math.pi * g.radius ** 3
    if isinstance(g, Sphere):
        return 4.0 / 3.0 * math.pi * g.radius ** 3
    return 1.0


@dataclass(frozen=True)
class Shape:
    geometry: Geometry
    local_pose: Pose = field(default_factory=Pose)
    rgba: tuple[float, float, float, float] = (0.7, 0.7, 0.7, 1.0)


def centre_of_mass(shapes: "tuple[Shape, ...]") -> tuple[float, float, float]:
    """Volume-weighted centroid of shapes (uniform density), in the owner's frame."""
    vols = [volume(s.geometry) for s in shapes]
    total = sum(vols)
    return tuple(sum(v * float(s.local_pose.p[i]) for v, s in zip(vols, shapes)) / total
                 for i in range(3))  # type: ignore[return-value]


@dataclass(frozen=True)
class TactileTexture:
    """Surface relief that the tactile model adds to a contact footprint (issue 4)."""

    kind: Literal["smooth", "ridges", "bumps"] = "smooth"
    pitch_mm: float = 1.0
    amplitude_mm: float = 0.0


@dataclass(frozen=True)
class Body:
    """A rigid body made of primitive shapes. mass == 0 makes it static."""

    name: str
    shapes: tuple[Shape, ...]
    pose: Pose
    mass: float = 0.0
    friction: float = 0.8
    restitution: float = 0.0
    texture: TactileTexture | None = None

    def __post_init__(self) -> None:
        if not self.shapes:
            raise ValueError(f"body {self.name!r} has no shapes")
        if self.mass < 0:
            raise ValueError(f"body {self.name!r}: mass must be >= 0, got {self.mass}")

    @property
    def static(self) -> bool:
        return self.mass == 0.0


@dataclass(frozen=True)
class Link:
    """One moving link of an articulated object, attached by a joint to its parent. Its
    centre of mass is the centroid of its shapes (uniform density)."""

    name: str
    shapes: tuple[Shape, ...]
    mass: float
    parent: str  # name of the parent link, or "base"
    joint_type: Literal["revolute", "prismatic"]
    joint_pose: Pose  # joint frame in the parent's frame
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    limits: tuple[float, float] = (-3.14159, 3.14159)
    friction: float = 0.0  # joint friction (N or N m) resisting motion
    damping: float = 0.0
    contact_friction: float = 0.8
    texture: TactileTexture | None = None


@dataclass(frozen=True)
class Articulation:
    """A base body (static if base_mass == 0) with a chain or tree of jointed links."""

    name: str
    base_shapes: tuple[Shape, ...]
    pose: Pose
    links: tuple[Link, ...]
    base_mass: float = 0.0
    friction: float = 0.8

    def joint_names(self) -> list[str]:
        return [link.name for link in self.links]


@dataclass(frozen=True)
class Camera:
    """A fixed camera looking from eye to target (world frame)."""

    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    fov_deg: float = 60.0


@dataclass(frozen=True)
class Scene:
    bodies: tuple[Body, ...] = ()
    articulations: tuple[Articulation, ...] = ()
    head_camera: Camera = Camera(eye=(1.05, 0.0, 0.55), target=(0.45, 0.0, 0.05))

    def __post_init__(self) -> None:
        names = [b.name for b in self.bodies] + [a.name for a in self.articulations]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise ValueError(f"scene names must be unique, repeated: {dupes}")
