"""SAPIEN/PhysX engine settings (`sim.engine.<key>=...`); the defaults are the tuned ones."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ManiSkillSettings:
    physics_hz: float = 240.0
    solver_position_iterations: int = 30
    solver_velocity_iterations: int = 4
    arm_stiffness: float = 4.0e4  # N m/rad: stiff enough to track like a position servo
    arm_damping: float = 400.0  # ~critical for the Panda links: c/k = 10 ms, inside 50 ms
    pad_friction: float = 1.0
    table_friction: float = 1.0
    contact_offset: float = 0.002  # m: PhysX's default 2 cm reports far-away pairs as contacts
