"""A scripted press-and-drag on a fixed block, the same in every simulator: the tactile
model's cross-simulator check, its picture strip and its benchmark all run this one
procedure.

The gripper points down around a static 4 cm block, closes to ~20 N per pad (press), then
rises in 0.4 mm steps, so the block's faces slide towards the fingertips (pad +x): the gel
first sticks and shears (drag), then saturates at mu F_n / k_t (slip).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harness.checks.adapter_checks import BLOCK_HALF, GRASP_DOWN
from harness.kernel.geometry import Pose, rotation_delta
from harness.kernel.scene import Body, Box, Scene, Shape, TactileTexture
from harness.kernel.sim import SimAdapter
from harness.kernel.types import GRIPPER_MAX
from harness.tactile.sensor import TactileReading
from harness.tasks.base import TABLE

PRESS_OPENING = 0.01  # m per finger: 1 cm inside the 2 cm half-width, ~20 N per pad
DRAG_STEP = 0.0004  # m of rise per control step


@dataclass
class ProbeFrames:
    """Readings at the end of each phase, and every step of the whole sequence."""

    press: TactileReading
    drag: TactileReading
    slip: TactileReading
    sequence: list[tuple[str, TactileReading]]


def probe_scene(texture: TactileTexture | None = None) -> Scene:
    block = Body("block", (Shape(Box((BLOCK_HALF,) * 3), rgba=(0.2, 0.6, 0.2, 1.0)),),
                 Pose([0.5, 0.0, BLOCK_HALF]), mass=0.0, friction=0.8, texture=texture)
    return Scene(bodies=(TABLE, block))


def press_and_drag(sim: SimAdapter, press_steps: int = 6, stick_steps: int = 3,
                   slip_steps: int = 12, texture: TactileTexture | None = None) -> ProbeFrames:
    sim.load_scene(probe_scene(texture))
    sim.reset_robot(Pose([0.5, 0.0, BLOCK_HALF + 0.002], GRASP_DOWN), GRIPPER_MAX)
    seq: list[tuple[str, TactileReading]] = []
    opening = GRIPPER_MAX
    for _ in range(press_steps):
        opening = max(PRESS_OPENING, opening - 0.01)
        sim.step([0, 0, 0, 0, 0, 0, opening])
        seq.append(("press", sim.tactile_reading()))
    press = seq[-1][1]
    start = sim.state().robot.ee_pose
    for k in range(stick_steps + slip_steps):
        # Servo along a straight vertical path: friction drags the arm aside differently in
        # each engine, and delta actions from the measured pose would let that drift add up.
        target = start.p + [0.0, 0.0, DRAG_STEP * (k + 1)]
        ee = sim.state().robot.ee_pose
        turn = rotation_delta(ee.q, start.q)
        sim.step(np.concatenate([target - ee.p, turn, [PRESS_OPENING]]))
        seq.append(("drag" if k < stick_steps else "slip", sim.tactile_reading()))
    drag = seq[press_steps + stick_steps - 1][1]
    return ProbeFrames(press, drag, seq[-1][1], seq)
