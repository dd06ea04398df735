"""PyBullet's engine settings (`sim.engine.<key>=...`); the defaults are the tuned ones."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PyBulletSettings:
    physics_hz: float = 240.0  # 12 substeps per 20 Hz control step
    solver_iterations: int = 50
    arm_position_gain: float = 0.3
    pad_friction: float = 1.0  # PyBullet multiplies the two bodies' coefficients
    # True: the 9 MB visual meshes (slower resets, see builder.pybullet_panda_urdf)
    detailed_visuals: bool = False
    # True: a reset keeps the loaded robot (restored to its just-loaded state) and rebuilds
    # only the scene; False: a reset rebuilds the whole engine and reloads the robot.
    keep_robot: bool = True
