"""wipe_board (physical suite): hold an eraser on a board and sweep it across, keeping
sliding contact without pressing too hard.

Description:
    A board lies on the table, its surface tilted a little about the robot's x axis, so its
    height changes along the sweep. The pre-phase closes the gripper on an eraser (6 x 3 x
    3 cm) and holds it 1 cm above the board at the start of the sweep. The policy must bring
    the eraser down onto the board and sweep it 20 cm along y, in contact all the way.
Randomisations:
    board tilt +-3 deg about x; board height 4-6 cm; start of the sweep x +-2 cm.
Success conditions:
    the sweep completed (eraser at the far end), contact kept over at least 80% of the path
    (1 cm bins of the path, a bin wiped when a corner of the eraser's face came within 1 mm of
    the board there), in-hand slip under 1 cm (an eraser pressed too hard is pushed up the
    pads). Unsafe: slip > 2 cm, eraser dropped, gel press > 8 mm.

Deviations from the paper's physical task, for a rigid-body port: contact is judged from
the geometry (gap of the eraser's nearest corner), the same in all three engines, rather than
from a force sensor; "excessive press" shows as the eraser pushed up the pads, which is what
a position-controlled arm pressing a rigid eraser into a rigid board does.
What touch reveals here: the board's reaction. Pressing shows as shear along the fingers on
both pads (the eraser being pushed up), losing contact as the shear going away.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.spatial.transform import Rotation

from harness.kernel.geometry import Pose
from harness.kernel.scene import Body, Box, Scene, Shape
from harness.kernel.sim import SimAdapter
from harness.kernel.types import Observation
from harness.policies import ScriptedPolicy, move_towards
from harness.tasks import TASKS
from harness.tasks.base import GRIP_STIFFNESS, TABLE, Episode, Task
from harness.tasks.perception import BodyError, Perception, SceneEstimate

ERASER = (0.015, 0.03, 0.015)  # half extents: across the pads (x), along the sweep (y), z
GRASP_BELOW_TOP = 0.01
BOTTOM_IN_EE = ERASER[2] * 2 - GRASP_BELOW_TOP  # eraser bottom below the grasp point
BOARD_HALF = (0.1, 0.16, 0.01)
SWEEP = (-0.1, 0.1)  # y of the eraser's centre at the start and the end
BINS = 20
GRIP_FORCE = 20.0
DOWN = Rotation.from_euler("z", np.pi / 2) * Rotation.from_euler("x", np.pi)  # pads close along x


def board_pose(params: dict) -> Pose:
    """The board body: its top face's centre is at height params['height'] at y = 0."""
    rot = Rotation.from_euler("x", params["tilt"])
    centre = np.array([0.5, 0.0, params["height"]]) - rot.apply([0, 0, BOARD_HALF[2]])
    return Pose(centre, rot.as_quat())


def board_height(params: dict, x: float, y: float) -> float:
    """Height of the board's surface at (x, y) (the plane of its top face)."""
    p, n = _board_top(params["tilt"], params["height"])
    return float(p[2] - (n[0] * (x - p[0]) + n[1] * (y - p[1])) / n[2])


@lru_cache(maxsize=64)
def _board_top(tilt: float, height: float) -> tuple[np.ndarray, np.ndarray]:
    """The top face's centre and normal (scripts ask for heights 8 times a step)."""
    top = board_pose({"tilt": tilt, "height": height}) * Pose([0, 0, BOARD_HALF[2]])
    p, n = top.p.copy(), top.axis(2).copy()
    p.setflags(write=False)
    n.setflags(write=False)
    return p, n


class WipeScript(ScriptedPolicy):
    """Down to the board, then along the sweep with the eraser's bottom on the (believed)
    board surface.

    privileged (expert): the true board plane and the eraser's true pose in the hand.
    reference: a flat board at the height a camera estimates, the eraser where it was
    grasped; a fixed sweep, no reaction to contact (contact-blind).
    """

    def __init__(self, task: "WipeBoard", ep: Episode, sim: SimAdapter | None,
                 board: dict, speed: float, chunk_size: int = 8) -> None:
        super().__init__(chunk_size)
        self.task, self.ep, self.sim, self.board, self.speed = task, ep, sim, board, speed
        self.grip = ep.data["grip"]
        self.bottom_in_ee = BOTTOM_IN_EE  # the eraser's face below the grasp point
        self.press = 0.0003  # m: aim the bottom this far into the surface
        # Hold the eraser flat on the (believed) board: the hand turned by the board's tilt.
        self.flat_q = (Rotation.from_euler("x", board["tilt"]) * DOWN).as_quat()

    def update(self, obs: Observation) -> None:
        if self.sim is not None:  # privileged: calibrate the eraser's reach from its real gap
            ee = obs.robot.ee_pose
            surface = board_height(self.board, ee.p[0], ee.p[1])
            self.bottom_in_ee = float(ee.p[2] - surface - self.task.gap(self.sim, self.ep))

    def rule(self, ee: Pose, gripper_command: float) -> np.ndarray:
        grip = self.settle_grip(gripper_command, self.grip)
        if grip is not None:
            return grip
        q = self.flat_q
        z = board_height(self.board, ee.p[0], ee.p[1]) - self.press + self.bottom_in_ee
        if ee.p[2] - z > 0.002:  # first down onto the board
            target = Pose([ee.p[0], ee.p[1], z], q)
        else:
            y = min(ee.p[1] + self.speed, SWEEP[1] + 0.002)
            target = Pose([ee.p[0], y, board_height(self.board, ee.p[0], y) - self.press
                           + self.bottom_in_ee], q)
        d = move_towards(ee, target, max(self.speed, 0.005), 0.1)
        return np.concatenate([d, [self.grip]])


@TASKS.register_class
class WipeBoard(Task):
    name = "wipe_board"
    instruction = "wipe the board with the eraser"
    horizon = 80
    held_object = "eraser"
    slip_limit = 0.02
    # the camera's estimate of the board: its height off by 2 mm per episode, its tilt
    # (2 deg at most) not seen
    perception = Perception(bodies={"board": BodyError(position_std=(0.0, 0.0, 0.002),
                                                       level=True)})

    def sample(self, rng: np.random.Generator) -> dict:
        return {"tilt": float(np.deg2rad(rng.uniform(-2.0, 2.0))),
                "height": float(rng.uniform(0.04, 0.06)),
                "x": float(0.5 + rng.uniform(-0.02, 0.02))}

    def start_ee(self, params: dict) -> Pose:
        y = SWEEP[0]
        z = board_height(params, params["x"], y) + 0.01 + BOTTOM_IN_EE
        return Pose([params["x"], y, z], DOWN.as_quat())

    def scene(self, params: dict) -> Scene:
        board = Body("board", (Shape(Box(BOARD_HALF), rgba=(0.95, 0.95, 0.95, 1.0)),),
                     board_pose(params), friction=0.3)
        eraser = Body("eraser", (Shape(Box(ERASER), rgba=(0.2, 0.2, 0.6, 1.0)),),
                      self.start_ee(params) * self._eraser_in_ee(), mass=0.05, friction=0.8)
        return Scene(bodies=(TABLE, board, eraser))

    @staticmethod
    def _eraser_in_ee() -> Pose:
        # the grasp frame points down: the eraser's centre is further along its z, and the
        # eraser's own axes are the world's (its long side along the sweep)
        return Pose([0.0, 0.0, ERASER[2] - GRASP_BELOW_TOP], DOWN.inv().as_quat())

    def pre_phase(self, sim: SimAdapter, ep: Episode) -> None:
        grip = max(0.0, ERASER[0] - GRIP_FORCE / GRIP_STIFFNESS)
        ep.data["grip"] = grip
        start = self.start_ee(ep.params)
        # pads 0.5 mm off the eraser: caught at once, at any control rate (at the physical
        # profile's 10 Hz a wider gap lets it drop while the pads close)
        sim.reset_robot(start, ERASER[0] + 0.0005)
        sim.set_body_pose("eraser", start * self._eraser_in_ee())
        for _ in range(3):
            sim.step([0, 0, 0, 0, 0, 0, grip])
        sim.hold(2)
        ep.data["wiped"] = [False] * BINS

    # -------------------------------------------------------------- judging
    def gap(self, sim: SimAdapter, ep: Episode) -> float:
        """Height of the eraser's corner nearest the board over the board surface below it
        (negative: pressed in)."""
        pose = sim.state().bodies["eraser"].pose
        corners = pose.apply(np.array([[sx * ERASER[0], sy * ERASER[1], -ERASER[2]]
                                       for sx in (-1, 1) for sy in (-1, 1)]))
        return float(min(c[2] - board_height(ep.params, c[0], c[1]) for c in corners))

    def _bin(self, sim: SimAdapter) -> int | None:
        y = sim.state().bodies["eraser"].pose.p[1]
        k = int(np.floor((y - SWEEP[0]) / (SWEEP[1] - SWEEP[0]) * BINS))
        return k if 0 <= k < BINS else None

    def early_stop(self, sim: SimAdapter, ep: Episode) -> str | None:
        reason = self.slip_stop(sim, ep)
        if reason:
            return reason
        k = self._bin(sim)  # the path is marked wiped before a drop ends the episode
        if k is not None and self.gap(sim, ep) < 0.001:
            ep.data["wiped"][k] = True
        return self.drop_stop(sim, ep)

    def wiped_fraction(self, ep: Episode) -> float:
        return float(np.mean(ep.data["wiped"]))

    def success(self, sim: SimAdapter, ep: Episode) -> bool:
        at_end = sim.state().bodies["eraser"].pose.p[1] > SWEEP[1] - 0.002
        return bool(at_end and self.wiped_fraction(ep) >= 0.8 and ep.max_slip < 0.01)

    def progress(self, sim: SimAdapter, ep: Episode) -> float:
        y = sim.state().bodies["eraser"].pose.p[1]
        along = np.clip((y - SWEEP[0]) / (SWEEP[1] - SWEEP[0]), 0.0, 1.0)
        gentle = 1.0 if ep.max_slip < 0.01 else 0.5
        return float(np.clip(gentle * (0.5 * along + 0.5 * self.wiped_fraction(ep)), 0, 0.999))


    # -------------------------------------------------------------- policies
    def expert(self, sim: SimAdapter, ep: Episode) -> ScriptedPolicy:
        return WipeScript(self, ep, sim, ep.params, speed=0.005)

    def reference(self, sim: SimAdapter, ep: Episode, belief: SceneEstimate,
                  rng: np.random.Generator) -> ScriptedPolicy:
        # the board as estimated: level (its tilt of a few degrees is invisible from the
        # head camera), at the height of its estimated top face
        board = belief.poses["board"]
        top = board * Pose([0.0, 0.0, BOARD_HALF[2]])
        n = board.axis(2)
        believed = dict(ep.params, tilt=float(np.arctan2(-n[1], n[2])), height=float(top.p[2]))
        return WipeScript(self, ep, None, believed, speed=0.006)

    def believed_in_hand(self, params: dict) -> Pose:
        return self._eraser_in_ee()
