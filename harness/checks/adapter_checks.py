"""Measurements of an adapter that the conformance tests, the parity report and the
benchmarks share: one procedure each, so a reported figure is the tested one."""

from __future__ import annotations

import time

import numpy as np
from scipy.spatial.transform import Rotation

from harness.kernel.geometry import Pose
from harness.kernel.scene import Body, Box, Scene, Shape
from harness.kernel.sim import SimAdapter
from harness.tasks.base import TABLE

BLOCK_HALF = 0.02
GRASP_DOWN = Rotation.from_euler("x", np.pi).as_quat()  # pointing down, fingers along y


def block_scene(mass: float = 0.2) -> Scene:
    block = Body("block", (Shape(Box((BLOCK_HALF,) * 3), rgba=(0.2, 0.6, 0.2, 1.0)),),
                 Pose([0.5, 0.0, BLOCK_HALF]), mass=mass, friction=0.8)
    return Scene(bodies=(TABLE, block))


def grasp_block(sim: SimAdapter, opening: float = 0.01, steps: int = 4) -> None:
    """Open gripper around the block's middle, then close to `opening` (~20 N per pad)."""
    sim.load_scene(block_scene())
    sim.reset_robot(Pose([0.5, 0.0, BLOCK_HALF], GRASP_DOWN), 0.039)
    for _ in range(steps):
        sim.step([0, 0, 0, 0, 0, 0, opening])


def _wiggle(n: int) -> list[np.ndarray]:
    return [np.array([0.0, 0.0, 0.004, 0.0, 0.0, 0.01 * (-1) ** k, 0.01]) for k in range(n)]


def restore_error(sim: SimAdapter, steps: int = 20) -> float:
    """Max pose-vector error (m / quaternion units / rad) between a 20-step trajectory from
    a mid-grasp snapshot and its replay after restoring that snapshot."""
    grasp_block(sim)
    sim.step([0, 0, 0.01, 0, 0, 0, 0.01])  # mid-grasp, in the air
    snap = sim.snapshot()
    first = []
    for a in _wiggle(steps):
        sim.step(a)
        first.append(sim.state().pose_vector())
    sim.restore(snap)
    err = 0.0
    for a, ref in zip(_wiggle(steps), first):
        sim.step(a)
        err = max(err, float(np.max(np.abs(sim.state().pose_vector() - ref))))
    sim.release(snap)
    return err


def held_block_rates(sim: SimAdapter, steps: int = 500) -> tuple[float, float]:
    """(control steps/s holding a block, both pads' contacts read every step; the engine's
    own rate on those same steps: steps over the time inside its physics substeps). Timing
    the engine inside the adapter's steps compares like with like: a bare-engine loop
    without the finger servo lets the fingers open and the block go (no contacts, cheap
    steps), which made the engine look up to 4x faster than it is here."""
    grasp_block(sim)
    action = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.01])
    with sim.timed() as clock:
        t0 = time.perf_counter()
        for k in range(steps):
            action[2] = 0.002 * (-1) ** k
            sim.step(action)
            sim.contacts("left"), sim.contacts("right")
        wall = time.perf_counter() - t0
    return steps / wall, steps / clock.engine_seconds


def raw_steps_per_second(sim: SimAdapter, steps: int = 500) -> float:
    """Control steps/s holding a block, contacts of both pads read every step."""
    return held_block_rates(sim, steps)[0]
