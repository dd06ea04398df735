"""Shared fixtures: every adapter the registry knows, and a toy scene for contract tests."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from adapters import ADAPTERS
from harness.geometry import Pose
from harness.scene import Body, Box, Scene, Shape
from harness.tasks.base import TABLE

BLOCK_HALF = 0.02
GRASP_DOWN = Rotation.from_euler("x", np.pi).as_quat()  # pointing down, fingers along y


def block_scene(mass: float = 0.2) -> Scene:
    block = Body("block", (Shape(Box((BLOCK_HALF,) * 3), rgba=(0.2, 0.6, 0.2, 1.0)),),
                 Pose([0.5, 0.0, BLOCK_HALF]), mass=mass, friction=0.8)
    return Scene(bodies=(TABLE, block))


def grasp_block(sim, opening: float = 0.01, steps: int = 4) -> None:
    """Open gripper around the block's middle, then close to `opening` (~20 N per pad)."""
    sim.load_scene(block_scene())
    sim.reset_robot(Pose([0.5, 0.0, BLOCK_HALF], GRASP_DOWN), 0.039)
    for _ in range(steps):
        sim.step([0, 0, 0, 0, 0, 0, opening])


@pytest.fixture(params=ADAPTERS.names(), scope="module")
def adapter(request):
    sim = ADAPTERS.get(request.param)()
    yield sim
    sim.close()
