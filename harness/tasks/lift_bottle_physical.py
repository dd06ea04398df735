"""lift_bottle_physical (physical suite): close on a bottle of unknown fill, lift it and hold.

Description:
    A bottle (6 cm diameter, 14 cm tall) stands on the table; its fill, hence its weight,
    is not known from the image. The pre-phase brings the open gripper around it from
    above, pads 8 mm off its sides. The policy must close to bilateral contact, choose the
    grip, lift the bottle 10 cm and hold it still there.
Randomisations:
    mass 0.15-0.6 kg (the fill); bottle x, y +-5 mm against the aim of the pre-phase;
    grasp height 10-12 cm above the base.
Success conditions:
    stable retention at the top of the lift: base 9 cm or more above the table, held by both
    pads, in-hand slip under 1.5 cm and no slip growth for 10 consecutive steps. Unsafe:
    slip > 3 cm, dropped, press > 8 mm.

Deviations from the paper's physical task, for a rigid-body port: a top-down pinch (the
real arm approaches from the side); in all three engines a rigid pinch creeps under load
well above the static m g / (2 mu) (about 4x is needed to keep the creep under 1 mm per
step at a 1 cm/step lift), so "sized for the weight" means that measured margin here.
What touch reveals here: the shear that comes before the slip. A grip sized for a nominal
bottle lets a full one creep down the pads, visible on both gels before the drop.
The bounded correction touch could make: at the grasp, one chunk of -gripper; the
reference keeps the tighter grip through the lift (tests/test_touch_corrections.py).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from harness.kernel.geometry import Pose
from harness.kernel.scene import Body, Cylinder, Scene, Shape
from harness.kernel.sim import SimAdapter
from harness.kernel.types import Observation
from harness.policies import ScriptedPolicy, move_towards
from harness.tasks import TASKS
from harness.tasks.base import GRIP_STIFFNESS, TABLE, Episode, Task
from harness.tasks.perception import Perception, SceneEstimate

RADIUS, HEIGHT, FRICTION = 0.03, 0.14, 0.6
BOTTLE_X = 0.5
LIFT = 0.10
HOLD_STEPS = 10
MARGIN = 8.0  # grip over the static m g / (2 mu) that keeps creep small (see above)
NOMINAL_MASS = 0.3  # what the reference sizes its grip for: a half-full bottle
DOWN = Rotation.from_euler("z", np.pi / 2) * Rotation.from_euler("x", np.pi)  # pads close along x


def grip_for_mass(mass: float, margin: float = MARGIN) -> float:
    """Finger command that squeezes with margin x the static holding force."""
    force = margin * mass * 9.81 / (2.0 * FRICTION)
    return max(0.0, RADIUS - force / GRIP_STIFFNESS)


class LiftHoldScript(ScriptedPolicy):
    """Close to the grip, lift, hold.

    privileged (expert): the bottle's weight sizes the grip; it tightens when it sees the
    bottle creep in the hand (slip growing).
    reference: a grip sized for a nominal bottle; contact-blind. Like every reference that
    holds an object, it keeps a grip made tighter by another policy (keep_tighter_grip).
    """

    def __init__(self, task: "LiftBottlePhysical", ep: Episode, sim: SimAdapter | None,
                 grip: float, start_z: float, chunk_size: int = 8) -> None:
        super().__init__(chunk_size)
        self.task, self.ep, self.sim, self.grip = task, ep, sim, grip
        self.top = start_z + LIFT
        self.last_slip = 0.0
        self.hold_q = task.grasp_pose(ep.params).q  # turned back to if anything turns it

    def update(self, obs: Observation) -> None:
        self.keep_tighter_grip(obs.robot.gripper_command)  # open until the pads close
        if self.sim is None:
            return
        slip = self.task.slip(self.sim, self.ep)
        if slip - self.last_slip > 0.0005:  # creeping: squeeze harder
            self.grip = max(0.0, self.grip - 0.002)
        self.last_slip = slip

    def rule(self, ee: Pose, gripper_command: float) -> np.ndarray:
        grip = self.settle_grip(gripper_command, self.grip)
        if grip is not None:  # close to the grip first
            return grip
        target = Pose([ee.p[0], ee.p[1], self.top], self.hold_q)
        d = move_towards(ee, target, 0.01, 0.1)
        return np.concatenate([d, [self.grip]])


@TASKS.register_class
class LiftBottlePhysical(Task):
    name = "lift_bottle_physical"
    instruction = "pick up the bottle and hold it"
    horizon = 60
    held_object = "bottle"
    slip_limit = 0.03
    reference_margin = 2.7  # the reference's grip over statics, for the nominal bottle
    perception = Perception(unseen=("mass",))  # the fill is not in the image

    def sample(self, rng: np.random.Generator) -> dict:
        return {"mass": float(rng.uniform(0.15, 0.6)),
                "dx": float(rng.uniform(-0.005, 0.005)),
                "dy": float(rng.uniform(-0.005, 0.005)),
                "grasp_height": float(rng.uniform(0.10, 0.12))}

    def scene(self, params: dict) -> Scene:
        bottle = Body("bottle", (Shape(Cylinder(RADIUS, HEIGHT), rgba=(0.25, 0.55, 0.75, 1.0)),),
                      Pose([BOTTLE_X + params["dx"], params["dy"], HEIGHT / 2 + 0.001]),
                      mass=params["mass"], friction=FRICTION)
        return Scene(bodies=(TABLE, bottle))

    def grasp_pose(self, params: dict) -> Pose:
        return Pose([BOTTLE_X, 0.0, params["grasp_height"]], DOWN.as_quat())

    def pre_phase(self, sim: SimAdapter, ep: Episode) -> None:
        sim.hold(5)  # let the bottle settle
        sim.reset_robot(self.grasp_pose(ep.params), RADIUS + 0.008)
        sim.hold(2)

    def reset(self, sim: SimAdapter, seed: int) -> Episode:
        ep = super().reset(sim, seed)
        ep.grasp_point_in_object = None  # no grasp yet: slip is measured from first hold
        return ep

    # -------------------------------------------------------------- judging
    def _base_height(self, sim: SimAdapter) -> float:
        return float(sim.state().bodies["bottle"].pose.p[2] - HEIGHT / 2)

    def early_stop(self, sim: SimAdapter, ep: Episode) -> str | None:
        held = self.touching_both_pads(sim, "bottle")
        if ep.grasp_point_in_object is None and held and \
                sim.gripper_command < RADIUS - 0.001:  # the grasp is made: slip counts now
            s = sim.state()
            ep.grasp_point_in_object = s.bodies["bottle"].pose.inv().apply(s.robot.ee_pose.p)
        reason = self.slip_stop(sim, ep)
        if reason:
            return reason
        slip = self.slip(sim, ep)
        steady = slip - ep.data.get("last_slip", 0.0) < 0.0005
        ep.data["last_slip"] = slip
        top = self._base_height(sim) > LIFT - 0.01 and held and slip < 0.015
        ep.data["steady_steps"] = ep.data.get("steady_steps", 0) + 1 if top and steady else 0
        return self.drop_stop(sim, ep)

    def dropped(self, sim: SimAdapter, ep: Episode) -> bool:
        """Out of the pads once lifted (before the grasp it stands on the table)."""
        return self._base_height(sim) > 0.03 and super().dropped(sim, ep)

    def success(self, sim: SimAdapter, ep: Episode) -> bool:
        return ep.data.get("steady_steps", 0) >= HOLD_STEPS

    def progress(self, sim: SimAdapter, ep: Episode) -> float:
        lift = np.clip(self._base_height(sim) / LIFT, 0.0, 1.0)
        held = 1.0 if self.touching_both_pads(sim, "bottle") else 0.3
        steady = ep.data.get("steady_steps", 0) / HOLD_STEPS
        return float(np.clip(held * (0.7 * lift + 0.3 * steady), 0.0, 0.999))


    # -------------------------------------------------------------- policies
    def expert(self, sim: SimAdapter, ep: Episode) -> ScriptedPolicy:
        return LiftHoldScript(self, ep, sim, grip_for_mass(ep.params["mass"]),
                              sim.state().robot.ee_pose.p[2])

    def reference(self, sim: SimAdapter, ep: Episode, belief: SceneEstimate,
                  rng: np.random.Generator) -> ScriptedPolicy:
        # it closes where its hand is, with a grip for a nominal bottle: the fill (mass)
        # is not in the image
        return LiftHoldScript(self, ep, None, grip_for_mass(NOMINAL_MASS, self.reference_margin),
                              self.grasp_pose(ep.params).p[2])
