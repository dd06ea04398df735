"""pull_out_key: turn a key in its lock to the angle at which it comes out, and pull it out.

Description:
    A key stands in a lock on the table: its flat bow sticks out above the lock's face
    plate, its shaft goes down through a keyhole, and under the plate a bit sticks out of
    the shaft sideways. The keyhole is a square hole the shaft turns in, with a notch on
    one side that only the bit fits through, so the key comes out only when the bit is
    turned under the notch (the compatible angle). Turning the key meets resistance: a
    brake inside the lock rubs on the part that turns with it. The pre-phase puts the open
    gripper around the bow (pads on its faces) and closes to light contact. The policy must
    grip, turn the key to the compatible angle (45-90 deg, always the same way round) and
    pull it straight out.
Randomisations:
    lock x, y +-5 mm; lock yaw +-45 deg; the key's angle -90..-45 deg off the compatible
    angle.
Success conditions:
    key raised 3.5 cm or more out of the lock (its bit 1.9 cm clear of the face plate),
    held by both pads, key tilt under 15 deg, lock not tipped (tilt under 15 deg), in-hand
    slip under 1.5 cm. Unsafe: slip > 1.5 cm, key dropped (no pad touches it), press > 8 mm.

Deviations from UniVTAC for a rigid-body port: the key is a jointed link of the lock (a
revolute joint for the turn, then a prismatic joint along the keyhole for the pull)
rather than a free body, and the lock is fixed to the table, so the key's tilt and "lock
not tipped" hold by construction (they are still checked); "pulled out" is a set rise
along the keyhole (3.5 cm) rather than a height above the table. Only geometry decides
when the key can come out: the bit is a collision box under the face plate (a separate
static body) and passes the notch only within about +-3 deg of the compatible angle.
The turning resistance is Coulomb friction from a weighted brake shoe (a second
articulation on a horizontal hinge, a stand-in for a lock's spring-loaded detent) leaning
on a round rim of the plug, ~0.05 N m; both sides have friction 1.0, the one value that
gives the same pair coefficient in all three engines, and the contact normal is radial,
so no engine's spinning or torsional friction enters. Joint friction is not used because
ManiSkill3's PhysX joint friction is a coefficient on the joint's constraint force, not a
torque (a 0.1 and a 0.4 kg lever moved alike at the same value), and joint damping is not
used because PyBullet applies it explicitly: unstable on a light key, and the inertia
that steadies it makes PyBullet's stepwise arm motion twist the key in the pads. The bow
is flat, so the pads carry the turn by their normal forces (a round head, turned by
friction alone, crept in the pads under a steady torque in all three engines, at any
grip in PyBullet); the pads' give still leaves the key 1-4 deg behind the hand in
PyBullet and MuJoCo (about 0 in ManiSkill3).
What touch reveals here: whether the key actually comes. A key pulled off its angle is
blocked by the plate and the pads slide up the bow: shear along the fingers on both pads
while the key stays (the reference's failure, which the camera cannot see inside the
lock); and while turning, the torque the lock resists with (pressure moving to opposite
edges of the two pads) and the key lagging the hand in the pads' give.
The bounded correction touch could make: as the grip settles on the bow while the key
turns (a touch-onset event), one chunk of +dz; the reference turns and pulls on from there
(tests/test_touch_corrections.py). A key pulled off its angle would need a turn of a few
degrees, well below one chunk of the shared residual size (8 x 0.05 rad), which the
reference's own yaw servo would also undo: the main job shows no gain on this task.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from harness.kernel import scipy_rotation as sr
from harness.kernel.geometry import Pose, heading
from harness.kernel.scene import Articulation, Body, Box, Link, Scene, Shape, Sphere
from harness.kernel.sim import SimAdapter
from harness.kernel.types import GRIPPER_MAX, Observation
from harness.policies import ScriptedPolicy, move_towards
from harness.tasks import TASKS
from harness.tasks.base import GRIP_STIFFNESS, TABLE, Episode, Task
from harness.tasks.perception import BodyError, Perception, SceneEstimate

# Lock (slot frame: origin on the keyhole's axis at the top of the face plate, z up, x
# towards the notch). All in metres.
LOCK_X = 0.5
LOCK_HEIGHT = 0.06  # face plate top above the table
PLATE_HALF = 0.05  # the lock's half width
PLATE_THICK = 0.006
CAVITY_HALF = 0.042  # the bit, the plug and the brake sit in a cavity under the plate
HOLE_HALF = 0.0045  # square hole the shaft turns in
NOTCH_END = 0.016  # the notch runs along +x from the hole to here
NOTCH_HALF = 0.0022  # half width of the notch
# Key (key frame: on the axis, at the plate top when the key is fully in, x along the bit).
BIT_LEN = 0.013  # from the axis
BIT_HALF_THICK = 0.0015
BIT_TOP, BIT_BOTTOM = -0.008, -0.016  # 2 mm under the plate's underside
SHAFT_HALF = (0.002, 0.0015)
# The bow (the flat head the pads hold): 2.8 cm wide along the bit, 1.2 cm thick (a key's
# plastic head), 2.4 cm tall. Thick enough for a 12 N pinch at a closed command.
BOW_HALF = (0.014, 0.006, 0.012)
BOW_BOTTOM = 0.015  # above the plate, the key fully in
GRASP_Z = BOW_BOTTOM + BOW_HALF[2]  # grasp centre on the bow, in the key frame
KEY_MASS = 0.03
KEY_FRICTION = 0.8
PULL_DAMPING = 0.2  # N s/m
# The turning resistance is a brake: a weighted shoe on a horizontal hinge (a second
# articulation, a stand-in for a lock's spring-loaded detent) leans on the plug's rim (the
# plug is the part of the lock that turns with the key; its rim is a sphere, round in
# every engine: PhysX's cylinders are facetted). Coulomb friction, whatever the speed:
# mu x load x rim radius. Both sides have friction 1.0, the one value that means
# the same pair coefficient in all three engines (PyBullet multiplies the two, PhysX
# averages them, MuJoCo takes the larger), and the contact normal is horizontal (radial),
# so no engine's torsional or spinning friction enters.
RIM_RADIUS, RIM_Z = 0.014, -0.038
PLUG_MASS = 0.02
HINGE = (RIM_RADIUS + 0.006, -0.030)  # the shoe's hinge (x, z), axis along the lock's y
SHOE_MASS = 0.3  # leans ~3.3 N on the rim: ~0.046 N m of resistance
PULL_LIMIT = 0.06
PULL_SUCCESS = 0.035  # the bit is 1.9 cm clear of the plate
BIT_ENTERS = -PLATE_THICK - BIT_TOP  # the pull at which the bit reaches the plate

# The angular clearance of the bit in the notch (the bit's outer corner meets the notch's
# side): the geometry's, for the docstring and the scripts' tolerance.
CLEARANCE = float(np.arcsin((NOTCH_HALF - BIT_HALF_THICK) / BIT_LEN))

DOWN = Rotation.from_euler("x", np.pi)  # grasp frame pointing down, x along world x
_DOWN_QUAT = DOWN.as_quat().tolist()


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
    bx, by, bz = BOW_HALF
    return (
        _box(-sx, sx, -sy, sy, BIT_BOTTOM, BOW_BOTTOM, metal),  # shaft
        _box(0.0, BIT_LEN, -BIT_HALF_THICK, BIT_HALF_THICK, BIT_BOTTOM, BIT_TOP, metal),
        _box(-bx, bx, -by, by, BOW_BOTTOM, BOW_BOTTOM + 2 * bz, (0.2, 0.45, 0.8, 1.0)),
    )


def shoe_shapes() -> tuple[Shape, ...]:
    """The brake shoe in its hinge frame: a pad whose face touches the rim, a bar up to the
    hinge and an arm with the weight out beyond it, so gravity turns the pad into the rim
    (load = weight x its lever / the pad's lever, ~1.1 x its weight)."""
    grey = (0.35, 0.35, 0.4, 1.0)
    face = RIM_RADIUS - HINGE[0]  # the pad's face, in the hinge frame (x)
    pad_z = RIM_Z - HINGE[1]
    return (_box(face, face + 0.004, -0.006, 0.006, pad_z - 0.004, pad_z + 0.004, grey),
            _box(face + 0.004, face + 0.009, -0.006, 0.006, pad_z - 0.004, 0.003, grey),
            _box(face + 0.009, 0.016, -0.006, 0.006, -0.003, 0.003, grey),
            _box(0.010, 0.020, -0.008, 0.008, -0.008, 0.004, grey))


def hand_yaw(ee: Pose) -> float:
    """A frame's yaw about world z, the heading of its x axis (the grasp frame's: it points
    down throughout this task; the slot's and the key's: the notch and the bit)."""
    return heading(ee)


def wrap(a: float) -> float:
    return float((a + np.pi) % (2.0 * np.pi) - np.pi)


def grasp_rotation(yaw: float) -> np.ndarray:
    # (Rotation.from_euler("z", yaw) * DOWN).as_quat(), with scipy's numbers, cheaper
    return sr.compose(sr.axis_quat("z", float(yaw)), _DOWN_QUAT)


class KeyScript(ScriptedPolicy):
    """Grip, turn the hand about the key's axis, pull straight up.

    privileged (expert): the key's true angle every step, so it turns until the key (not
    the hand: the pads give a little) is inside the notch's clearance; it pulls only when
    aligned and, if the key stops coming while the hand rises (blocked, or slipping in the
    pads), goes back down and re-aligns (contact-aware).
    reference: the turn the camera sees the key needs (the notch against the bow, with an
    estimation error), done by the hand in a fixed time with a fixed grip, in the belief
    that the key turns with the hand; then a pull at a fixed speed whatever the key does
    (contact-blind).
    """

    def __init__(self, task: "PullOutKey", ep: Episode, sim: SimAdapter | None, grip: float,
                 turn: float, max_turn: float, pull_speed: float, start: Pose,
                 chunk_size: int = 8) -> None:
        super().__init__(chunk_size)
        self.task, self.ep, self.sim, self.grip = task, ep, sim, grip
        self.hold_p = start.p.copy()  # the grasp centre on the key's axis
        self.goal_yaw = hand_yaw(start) + turn
        self.max_turn, self.pull_speed = max_turn, pull_speed
        self.pull_to = self.hold_p[2] + PULL_SUCCESS + 0.02  # margin for some slip
        self.aligned = sim is None  # the reference pulls as soon as its turn is done
        self.backing_off = False

    def update(self, obs: Observation) -> None:
        self.keep_tighter_grip(obs.robot.gripper_command)
        if self.sim is None:
            return
        ee = obs.robot.ee_pose
        q_turn, q_pull = self.task.key_joints(self.sim)
        err = self.ep.params["turn"] - q_turn  # how far the key still has to turn
        # Turn on until the key (not the hand: the pads give a little) is well inside the
        # notch's clearance, then hold the hand there; chasing the last fraction of a
        # degree only rocks the key in the pads' give.
        self.goal_yaw = hand_yaw(ee) + (err if abs(err) > 0.4 * CLEARANCE else 0.0)
        rise = ee.p[2] - self.hold_p[2]
        if rise - q_pull > 0.004:  # the hand rises and the key does not: blocked
            self.backing_off = True
        if self.backing_off and rise - q_pull < 0.001:
            self.backing_off = False
        # Once the bit is in the notch the notch holds the angle: keep pulling.
        self.aligned = abs(err) < 0.4 * CLEARANCE or q_pull > BIT_ENTERS + 0.0005

    def rule(self, ee: Pose, gripper_command: float) -> np.ndarray:
        grip = self.settle_grip(gripper_command, self.grip)
        if grip is not None:
            return grip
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


@TASKS.register_class
class PullOutKey(Task):
    name = "pull_out_key"
    instruction = "turn the key and pull it out of the lock"
    horizon = 80
    held_object = "lock/key"
    # the grip at the grasp and as it settles on the bow; a blocked pull shears the pads
    decision_events = ("grasp", "touch_onset", "shear")
    slip_limit = 0.015
    expert_force = 10.0  # N per pad: the pads' couple on the bow, ~4x the lock's resistance
    expert_turn = 0.06  # rad per step (1.2 rad/s)
    reference_force = 5.0  # N per pad: ~2x, enough to turn the key
    reference_turn_steps = 12  # the reference turns in a fixed 0.6 s, whatever the angle
    # the camera sees the bow but not the bit inside the lock: its estimate of the key's
    # angle about the keyhole (the key frame's z) is off by 7 deg per episode
    perception = Perception(bodies={"lock/key": BodyError(angle_std=(0.0, 0.0, np.deg2rad(7.0)))})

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
        # The lock's chain: a static stub (base) -> the plug (turns about the keyhole's axis)
        # -> the key (slides out along it). The plug is built turned back by the episode's
        # angle, so the key starts at joint position 0, off the notch. Nothing but the
        # key's bit touches the lock body, so the three engines' collision rules agree.
        plug = Link("plug", (Shape(Sphere(RIM_RADIUS), Pose([0.0, 0.0, RIM_Z]),
                                   (0.55, 0.5, 0.3, 1.0)),), mass=PLUG_MASS, parent="base",
                    joint_type="revolute",
                    joint_pose=Pose(q=Rotation.from_euler("z", -params["turn"]).as_quat()),
                    axis=(0.0, 0.0, 1.0), limits=(-0.5, 2.5), friction=0.0,
                    contact_friction=1.0)
        key = Link("key", key_shapes(), mass=KEY_MASS, parent="plug",
                   joint_type="prismatic", joint_pose=Pose(), axis=(0.0, 0.0, 1.0),
                   limits=(0.0, PULL_LIMIT), friction=0.0, damping=PULL_DAMPING,
                   contact_friction=KEY_FRICTION)
        stub = (_box(-0.002, 0.002, -0.002, 0.002, RIM_Z - 0.002, RIM_Z + 0.002),)
        art = Articulation("lock", stub, slot, (plug, key))
        # The brake: its base is a speck on the hinge; the shoe turns about the lock's y.
        shoe = Link("shoe", shoe_shapes(), mass=SHOE_MASS, parent="base",
                    joint_type="revolute", joint_pose=Pose(), axis=(0.0, 1.0, 0.0),
                    limits=(-0.2, 0.4), friction=0.0, contact_friction=1.0)
        brake = Articulation("brake", (_box(-0.001, 0.001, -0.001, 0.001, -0.001, 0.001),),
                             slot * Pose([HINGE[0], 0.0, HINGE[1]]), (shoe,))
        return Scene(bodies=(TABLE, lock), articulations=(art, brake))

    # -------------------------------------------------------------- geometry of the episode
    def key_yaw(self, params: dict, q_turn: float) -> float:
        """The bit's direction (world yaw) at a turn joint position."""
        return params["yaw"] - params["turn"] + q_turn

    def grasp_pose(self, params: dict) -> Pose:
        """Pads on the bow's faces (closing along the key's y), the grasp centre in the
        bow's middle; of the two yaws that do that, the one that keeps the turn nearest
        the wrist's rest."""
        yaw = self.key_yaw(params, 0.0)
        yaw = wrap(yaw + params["turn"] / 2.0)
        yaw = yaw - np.pi if yaw > np.pi / 2 else (yaw + np.pi if yaw < -np.pi / 2 else yaw)
        yaw -= params["turn"] / 2.0
        p = self.slot_pose(params).apply([0.0, 0.0, GRASP_Z])
        return Pose(p, grasp_rotation(yaw))

    def pre_phase(self, sim: SimAdapter, ep: Episode) -> None:
        grasp = self.grasp_pose(ep.params)
        sim.hold(3)
        # The open fingers (3.9 cm each side) clear the bow: start around it.
        sim.reset_robot(grasp, GRIPPER_MAX)
        sim.hold(2)
        for _ in range(3):  # close to light contact: ~2 N per pad
            sim.step([0, 0, 0, 0, 0, 0, BOW_HALF[1] - 0.001])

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

    def progress(self, sim: SimAdapter, ep: Episode) -> float:
        q_turn, q_pull = self.key_joints(sim)
        turn = ep.params["turn"]
        aligned = 1.0 - np.clip(abs(turn - q_turn) / turn, 0.0, 1.0)
        pulled = np.clip(q_pull / PULL_SUCCESS, 0.0, 1.0)
        held = 1.0 if self.touching_both_pads(sim, "lock/key") else 0.5
        return float(held * (0.4 * aligned + 0.6 * pulled))


    # -------------------------------------------------------------- policies
    def expert(self, sim: SimAdapter, ep: Episode) -> ScriptedPolicy:
        grip = BOW_HALF[1] - self.expert_force / GRIP_STIFFNESS
        return KeyScript(self, ep, sim, grip, turn=0.0, max_turn=self.expert_turn,
                         pull_speed=0.005, start=self.grasp_pose(ep.params))

    def reference(self, sim: SimAdapter, ep: Episode, belief: SceneEstimate,
                  rng: np.random.Generator) -> ScriptedPolicy:
        # the turn the estimate shows the key needs: the lock's compatible heading (the
        # slot frame's x) against the bit's (the key's x)
        turn = wrap(hand_yaw(belief.poses["slot"]) - hand_yaw(belief.poses["lock/key"]))
        grip = BOW_HALF[1] - self.reference_force / GRIP_STIFFNESS
        start = sim.perceived_robot().ee_pose  # its hand on the bow, as it feels it
        return KeyScript(self, ep, None, grip, turn=turn,
                         max_turn=abs(turn) / self.reference_turn_steps,
                         pull_speed=0.008, start=start)
