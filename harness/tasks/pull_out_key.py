"""pull_out_key: turn a key in its lock to the angle at which it comes out, and pull it out.

Description:
    A key stands in a lock on the table: its round head sticks out above the lock's face
    plate, its shaft goes down through a keyhole, and under the plate a bit sticks out of
    the shaft sideways. The keyhole is a square hole the shaft turns in, with a notch on
    one side that only the bit fits through, so the key comes out only when the bit is
    turned under the notch (the compatible angle). The pre-phase brings the open gripper
    down around the key's head and closes to light contact. The policy must choose the
    grip, turn the key (the lock resists the turn) to the compatible angle and pull it out.
Randomisations:
    lock x, y +-5 mm; lock yaw +-45 deg; the key's angle -90..-45 deg off the compatible
    angle (the turn it needs, always the same way round).
Success conditions:
    key raised 3.5 cm or more out of the lock (its bit 1.9 cm clear of the face plate),
    held by both pads, key tilt under 15 deg, lock not tipped (tilt under 15 deg), in-hand
    slip under 1.5 cm. Unsafe: slip > 1.5 cm, key dropped (no pad touches it), press > 8 mm.

Deviations from UniVTAC for a rigid-body port: the key is a jointed link of the lock (a
revolute joint for the turn, then a prismatic joint along the keyhole for the pull) rather
than a free body, because the adapters cannot start a free body inside a closed keyhole
without it being squeezed out in one engine or another; the lock is fixed to the table,
so "not tipped" and the key's tilt hold by construction (they are still checked). Only
the geometry decides when the key can come out: the bit is a collision box under the face
plate, which is a separate static body, and it passes the notch only within about +-4.4
deg of the compatible angle. The turning resistance is viscous joint damping (torque
proportional to the turn rate), not Coulomb joint friction: ManiSkill3's PhysX joint
friction is a coefficient on the joint's constraint force, not a torque, so the same
Link.friction would resist a light key's turn in PyBullet and MuJoCo and hardly at all in
ManiSkill3; damping means the same in all three adapters. The key's head is round (a
knob coaxial with the key), so the pads carry the turn by friction alone: rigid pads on a
flat bow would lock it geometrically, where a real gel lets a lightly held flat key roll.
What touch reveals here: a key that turns less than the hand (a light grip against the
lock's resistance shows as opposite shear across the two pads), and a key that does not
come when pulled (blocked by the plate: shear along the fingers on both pads as they slide
up the head) - the reference's two failures, neither of which the camera sees.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from adapters.base import SimAdapter
from harness.geometry import Pose
from harness.policies import ScriptedPolicy, approach_gripper
from harness.scene import Articulation, Body, Box, Cylinder, Link, Scene, Shape, Sphere
from harness.tasks.base import TABLE, Episode, Task, move_towards
from harness.types import GRIPPER_MAX, Observation

GRIP_STIFFNESS = 2000.0  # adapters.base.GripperModel: scripts plan forces with it

# Lock (slot frame: origin on the keyhole's axis at the top of the face plate, z up, x
# towards the notch). All in metres.
LOCK_X = 0.5
LOCK_HEIGHT = 0.04  # face plate top above the table
PLATE_HALF = 0.03  # the lock's half width
PLATE_THICK = 0.006
CAVITY_HALF = 0.021  # the bit and the plug turn in a square cavity under the plate
HOLE_HALF = 0.0045  # square hole the shaft turns in
NOTCH_END = 0.016  # the notch runs along +x from the hole to here
NOTCH_HALF = 0.0025  # half width of the notch
# Key (key frame: on the axis, at the plate top when the key is fully in, x along the bit).
BIT_LEN = 0.013  # from the axis
BIT_HALF_THICK = 0.0015
BIT_TOP, BIT_BOTTOM = -0.008, -0.016  # 2 mm under the plate's underside
SHAFT_HALF = (0.002, 0.0015)
HEAD_RADIUS = 0.010
HEAD_BOTTOM, HEAD_LEN = 0.015, 0.024
GRASP_Z = HEAD_BOTTOM + HEAD_LEN / 2.0  # grasp centre on the head, in the key frame
KEY_MASS = 0.03
KEY_FRICTION = 0.8
PULL_DAMPING = 0.2  # N s/m
# The turning resistance is friction on the table: the plug (the part of the lock that
# turns with the key) stands on three small feet on the table top inside the lock, loaded
# by a weight on a vertical slide (the seat) that does not turn. Its torque is
# mu x load x foot radius, Coulomb, whatever the speed.
FOOT_RADIUS, FOOT_AT = 0.003, 0.015  # foot spheres, and how far from the axis they stand
PLUG_FRICTION = 0.5  # feet on the table
PLUG_MASS = 0.02
SEAT_MASS = 0.75  # the load (a stand-in for a lock's springs): 0.063 N m of resistance
PULL_LIMIT = 0.06
PULL_SUCCESS = 0.035  # the bit is 1.9 cm clear of the plate

# The angular clearance of the bit in the notch (the bit's outer corner meets the notch's
# side): the geometry's, for the docstring and the scripts' tolerance.
CLEARANCE = float(np.arcsin((NOTCH_HALF - BIT_HALF_THICK) / BIT_LEN))

DOWN = Rotation.from_euler("x", np.pi)  # grasp frame pointing down, x along world x


def _box(x0: float, x1: float, y0: float, y1: float, z0: float, z1: float,
         rgba=(0.3, 0.32, 0.38, 1.0)) -> Shape:
    return Shape(Box(((x1 - x0) / 2, (y1 - y0) / 2, (z1 - z0) / 2)),
                 Pose([(x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2]), rgba)


def lock_shapes() -> tuple[Shape, ...]:
    """Face plate with the keyhole (square hole + notch towards +x) over a walled cavity."""
    w, h, t, c = PLATE_HALF, HOLE_HALF, PLATE_THICK, CAVITY_HALF
    plate = (0.72, 0.6, 0.25, 1.0)  # brass
    shapes = [
        _box(-w, w, h, w, -t, 0.0, plate),
        _box(-w, w, -w, -h, -t, 0.0, plate),
        _box(-w, -h, -h, h, -t, 0.0, plate),
        _box(NOTCH_END, w, -h, h, -t, 0.0, plate),
        _box(h, NOTCH_END, NOTCH_HALF, h, -t, 0.0, plate),
        _box(h, NOTCH_END, -h, -NOTCH_HALF, -t, 0.0, plate),
    ]
    z0, z1 = -LOCK_HEIGHT, -t
    shapes += [_box(c, w, -w, w, z0, z1), _box(-w, -c, -w, w, z0, z1),
               _box(-c, c, c, w, z0, z1), _box(-c, c, -w, -c, z0, z1)]
    return tuple(shapes)


def key_shapes() -> tuple[Shape, ...]:
    metal = (0.8, 0.8, 0.82, 1.0)
    sx, sy = SHAFT_HALF
    return (
        _box(-sx, sx, -sy, sy, BIT_BOTTOM, HEAD_BOTTOM, metal),  # shaft
        _box(0.0, BIT_LEN, -BIT_HALF_THICK, BIT_HALF_THICK, BIT_BOTTOM, BIT_TOP, metal),
        Shape(Cylinder(HEAD_RADIUS, HEAD_LEN), Pose([0.0, 0.0, GRASP_Z]),
              (0.2, 0.45, 0.8, 1.0)),  # the round head the pads hold
        # a thin flag on top of the head, along the bit: the key's angle, for a camera
        _box(-0.012, 0.012, -0.001, 0.001, HEAD_BOTTOM + HEAD_LEN, HEAD_BOTTOM + HEAD_LEN
             + 0.005, (0.9, 0.3, 0.2, 1.0)),
    )


def hand_yaw(ee: Pose) -> float:
    """The grasp frame's yaw about world z (it points down throughout this task)."""
    x = ee.axis(0)
    return float(np.arctan2(x[1], x[0]))


def wrap(a: float) -> float:
    return float((a + np.pi) % (2.0 * np.pi) - np.pi)


def grasp_rotation(yaw: float) -> np.ndarray:
    return (Rotation.from_euler("z", yaw) * DOWN).as_quat()


class KeyScript(ScriptedPolicy):
    """Grip, turn the hand about the key's axis, pull straight up.

    privileged (expert): the key's true angle every step, so it turns until the key (not
    the hand) is at the compatible angle, with a grip sized for the lock's resistance at
    its turn rate; it pulls only when aligned and, if the key stops coming while the hand
    rises (blocked, or slipping in the pads), goes back down and re-aligns (contact-aware).
    reference: the turn the camera sees the key needs (notch against the key's flag, with
    an estimation error), done by the hand in a fixed time with a fixed grip, in the
    belief that the key turns with the hand; then a pull at a fixed speed (contact-blind).
    """

    def __init__(self, task: "PullOutKey", ep: Episode, sim: SimAdapter | None, grip: float,
                 turn: float, max_turn: float, pull_speed: float, start: Pose,
                 chunk_size: int = 8) -> None:
        super().__init__(chunk_size)
        self.task, self.ep, self.sim, self.grip = task, ep, sim, grip
        self.hold_p = start.p.copy()  # the grasp centre on the key's axis
        self.goal_yaw = hand_yaw(start) + turn
        self.max_turn, self.pull_speed = max_turn, pull_speed
        self.pull_to = self.hold_p[2] + PULL_SUCCESS + 0.01
        self.aligned = sim is None  # the reference pulls as soon as its turn is done
        self.backing_off = False

    def update(self, obs: Observation) -> None:
        if self.sim is None:
            return
        ee = obs.robot.ee_pose
        q_turn, q_pull = self.task.key_joints(self.sim)
        err = self.ep.params["turn"] - q_turn  # how far the key still has to turn
        self.goal_yaw = hand_yaw(ee) + err
        rise = ee.p[2] - self.hold_p[2]
        if rise - q_pull > 0.004:  # the hand rises and the key does not: blocked
            self.backing_off = True
        if self.backing_off and rise - q_pull < 0.001:
            self.backing_off = False
        self.aligned = abs(err) < 0.3 * CLEARANCE or q_pull > 0.012

    def rule(self, ee: Pose, gripper_command: float) -> np.ndarray:
        if gripper_command > self.grip + 1e-4:
            return np.array([0, 0, 0, 0, 0, 0, approach_gripper(gripper_command, self.grip)])
        yaw_err = wrap(self.goal_yaw - hand_yaw(ee))
        p = self.hold_p.copy()
        p[2] = ee.p[2]
        if self.backing_off:
            p[2] = self.hold_p[2]
        elif abs(yaw_err) < 0.01 and self.aligned:
            p[2] = self.pull_to
        target = Pose(p, grasp_rotation(hand_yaw(ee) + yaw_err))
        d = move_towards(ee, target, self.pull_speed, self.max_turn)
        return np.concatenate([d, [self.grip]])


class PullOutKey(Task):
    name = "pull_out_key"
    instruction = "turn the key and pull it out of the lock"
    horizon = 80
    held_object = "lock/key"
    slip_limit = 0.015
    expert_force = 15.0  # N per pad: ~5x the torque the lock needs at the expert's turn rate
    expert_turn = 0.06  # rad per step (1.2 rad/s)
    reference_force = 6.0  # N per pad
    reference_turn_steps = 12  # the reference turns in a fixed 0.6 s, whatever the angle
    reference_angle_std = np.deg2rad(4.0)  # the camera's estimate of the turn needed

    def sample(self, rng: np.random.Generator) -> dict:
        return {"x": float(LOCK_X + rng.uniform(-0.005, 0.005)),
                "y": float(rng.uniform(-0.005, 0.005)),
                "yaw": float(np.deg2rad(rng.uniform(-45.0, 45.0))),
                "turn": float(np.deg2rad(rng.uniform(45.0, 90.0)))}

    def slot_pose(self, params: dict) -> Pose:
        return Pose([params["x"], params["y"], LOCK_HEIGHT],
                    Rotation.from_euler("z", params["yaw"]).as_quat())

    def scene(self, params: dict) -> Scene:
        slot = self.slot_pose(params)
        lock = Body("slot", lock_shapes(), slot, friction=0.8)
        # The chain: a static stub (base) -> the seat (slides vertically, carries the load,
        # never turns) -> the plug (turns; its feet stand on the table) -> the key (slides
        # out along the axis). Nothing of it touches the lock body but the key's bit (and
        # the feet the table), so the collision rules of the three engines agree. The plug
        # is built turned back by the episode's angle: the key starts at joint position 0,
        # off the notch.
        floor = -LOCK_HEIGHT
        seat = Link("seat", (_box(-0.006, 0.006, -0.006, 0.006, floor + 0.011, floor + 0.021,
                                  (0.4, 0.4, 0.4, 1.0)),), mass=SEAT_MASS, parent="base",
                    joint_type="prismatic", joint_pose=Pose(), axis=(0.0, 0.0, 1.0),
                    limits=(-0.004, 0.004), friction=0.0, damping=2.0)
        feet = tuple(Shape(Sphere(FOOT_RADIUS), Pose([FOOT_AT * np.cos(a), FOOT_AT * np.sin(a),
                                                      floor + FOOT_RADIUS]))
                     for a in (0.0, 2.0 * np.pi / 3.0, 4.0 * np.pi / 3.0))
        disk = Shape(Cylinder(0.016, 0.004), Pose([0.0, 0.0, floor + 0.008]),
                     (0.55, 0.5, 0.3, 1.0))
        plug = Link("plug", (disk, *feet), mass=PLUG_MASS, parent="seat",
                    joint_type="revolute",
                    joint_pose=Pose(q=Rotation.from_euler("z", -params["turn"]).as_quat()),
                    axis=(0.0, 0.0, 1.0), limits=(-0.5, 2.5), friction=0.0,
                    contact_friction=PLUG_FRICTION)
        key = Link("key", key_shapes(), mass=KEY_MASS, parent="plug",
                   joint_type="prismatic", joint_pose=Pose(), axis=(0.0, 0.0, 1.0),
                   limits=(0.0, PULL_LIMIT), friction=0.0, damping=PULL_DAMPING,
                   contact_friction=KEY_FRICTION)
        stub = (_box(-0.002, 0.002, -0.002, 0.002, floor + 0.014, floor + 0.018),)
        art = Articulation("lock", stub, slot, (seat, plug, key))
        return Scene(bodies=(TABLE, lock), articulations=(art,))

    # -------------------------------------------------------------- geometry of the episode
    def key_yaw(self, params: dict, q_turn: float) -> float:
        """The bit's direction (world yaw) at a turn joint position."""
        return params["yaw"] - params["turn"] + q_turn

    def grasp_pose(self, params: dict) -> Pose:
        """Pads across the flag (closing along the key's y), the grasp centre on the head's
        middle; of the two yaws that do that, the one that keeps the turn nearest the
        wrist's rest."""
        yaw = self.key_yaw(params, 0.0)
        yaw = wrap(yaw + params["turn"] / 2.0)
        yaw = yaw - np.pi if yaw > np.pi / 2 else (yaw + np.pi if yaw < -np.pi / 2 else yaw)
        yaw -= params["turn"] / 2.0
        p = self.slot_pose(params).apply([0.0, 0.0, GRASP_Z])
        return Pose(p, grasp_rotation(yaw))

    def pre_phase(self, sim: SimAdapter, ep: Episode) -> None:
        grasp = self.grasp_pose(ep.params)
        sim.hold(3)
        # The open fingers (3.9 cm each side) clear the head: start around it.
        sim.reset_robot(grasp, GRIPPER_MAX)
        sim.hold(2)
        for _ in range(3):  # close to light contact: ~2 N per pad
            sim.step([0, 0, 0, 0, 0, 0, HEAD_RADIUS - 0.001])

    # -------------------------------------------------------------- judging
    def key_joints(self, sim: SimAdapter) -> tuple[float, float]:
        j = sim.state().joints
        return float(j["lock/plug"]), float(j["lock/key"])

    def _tilts(self, sim: SimAdapter) -> tuple[float, float]:
        s = sim.state()
        key = float(np.arccos(np.clip(s.bodies["lock/key"].pose.axis(2)[2], -1.0, 1.0)))
        lock = float(np.arccos(np.clip(s.bodies["slot"].pose.axis(2)[2], -1.0, 1.0)))
        return key, lock

    def success(self, sim: SimAdapter, ep: Episode) -> bool:
        _, q_pull = self.key_joints(sim)
        key_tilt, lock_tilt = self._tilts(sim)
        return bool(q_pull >= PULL_SUCCESS and key_tilt < np.deg2rad(15.0)
                    and lock_tilt < np.deg2rad(15.0)
                    and self.touching_both_pads(sim, "lock/key")
                    and self.slip(sim, ep) < self.slip_limit)

    def early_stop(self, sim: SimAdapter, ep: Episode) -> str | None:
        reason = super().early_stop(sim, ep)
        if reason:
            return reason
        touching = any(c.body == "lock/key" for pad in ("left", "right")
                       for c in sim.contacts(pad))
        return None if touching else "dropped"

    def progress(self, sim: SimAdapter, ep: Episode) -> float:
        q_turn, q_pull = self.key_joints(sim)
        turn = ep.params["turn"]
        aligned = 1.0 - np.clip(abs(turn - q_turn) / turn, 0.0, 1.0)
        pulled = np.clip(q_pull / PULL_SUCCESS, 0.0, 1.0)
        held = 1.0 if self.touching_both_pads(sim, "lock/key") else 0.5
        return float(held * (0.4 * aligned + 0.6 * pulled))

    def debug(self, sim: SimAdapter, ep: Episode) -> str:
        q_turn, q_pull = self.key_joints(sim)
        ee = sim.state().robot.ee_pose
        return (f"key off {np.rad2deg(ep.params['turn'] - q_turn):+.2f} deg, "
                f"pulled {q_pull:.4f}, hand yaw {np.rad2deg(hand_yaw(ee)):+.1f} "
                f"slip {self.slip(sim, ep):.4f}")

    # -------------------------------------------------------------- policies
    def expert(self, sim: SimAdapter, ep: Episode) -> ScriptedPolicy:
        grip = HEAD_RADIUS - self.expert_force / GRIP_STIFFNESS
        return KeyScript(self, ep, sim, grip, turn=0.0, max_turn=self.expert_turn,
                         pull_speed=0.005, start=self.grasp_pose(ep.params))

    def reference(self, sim: SimAdapter, ep: Episode, rng: np.random.Generator) -> ScriptedPolicy:
        turn = ep.params["turn"] + rng.normal(0.0, self.reference_angle_std)
        grip = HEAD_RADIUS - self.reference_force / GRIP_STIFFNESS
        start = self.grasp_pose(ep.params)  # where it sent the hand (its own command)
        return KeyScript(self, ep, None, grip, turn=turn,
                         max_turn=abs(turn) / self.reference_turn_steps,
                         pull_speed=0.008, start=start)
