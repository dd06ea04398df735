"""put_bottle: carry an upright bottle to a shelf and set it down in the shelf's cavity.

Description:
    A bottle (6 cm diameter, 14 cm tall) stands on the table; a shelf stands beyond it, its
    top 6 cm high with a cavity 4 cm deep and 7.2 cm across (6 mm clearance per side) and
    14 cm long. The pre-phase closes the gripper on the bottle from above at the grasp
    height. The policy must lift the bottle over the shelf's rim, lower it into the cavity
    and let go, upright.
Randomisations:
    shelf x +-5 cm; bottle y +-3 cm; grasp height 11-12 cm above the bottle's base.
Success conditions:
    the bottle's base in the cavity: within 1 cm of its centre across (x), 5 cm along (y)
    and 1 cm of its floor, upright within 15 deg, released and still (UniVTAC's
    2 cm / 10 cm / 2 cm box). Unsafe: dropped, slip > 4 cm, press > 8 mm.

Deviations from UniVTAC, for a rigid-body port: the cavity is a pocket in the shelf's top
(set down from above) rather than a compartment entered from the side, and the bottle is
a plain cylinder (a neck would meet the Panda's palm at this grasp height).
What touch reveals here: the cavity's rim. A bottle lowered off-centre lands on the rim
and is pushed up the pads (shear along the fingers) before it reaches the believed floor.
The bounded correction touch could make: early, as the bottle loads the pads, one chunk of
-dz changes the grasp height the reference carries and lowers it at
(tests/test_touch_corrections.py); at the rim itself a shift of a few millimetres would
be needed, and the reference's carry back to its estimate undoes a larger one.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from harness.kernel.geometry import Pose
from harness.kernel.scene import Body, Box, Cylinder, Scene, Shape
from harness.tasks import TASKS
from harness.tasks.base import TABLE, Episode
from harness.tasks.perception import BodyError, Perception, SceneEstimate
from harness.tasks.placing import Placing, Spot

RADIUS, HEIGHT, MASS = 0.03, 0.14, 0.3
SHELF_TOP, FLOOR = 0.06, 0.02  # shelf top and cavity floor heights
CAVITY = (RADIUS + 0.006, 0.07)  # cavity half extents (x, y)
WALL = 0.03  # shelf material around the cavity
SHELF_X = 0.62
BOTTLE_X = 0.42
CARRY = SHELF_TOP + 0.02  # bottle base height while carrying
DOWN = Rotation.from_euler("z", np.pi / 2) * Rotation.from_euler("x", np.pi)  # pads close along x


def shelf_shapes() -> tuple[Shape, ...]:
    """Floor slab plus four walls around the cavity, in the shelf frame (origin on the
    table under the cavity's centre)."""
    cx, cy = CAVITY
    ox, oy = cx + WALL, cy + WALL
    h = (SHELF_TOP - FLOOR) / 2
    colour = (0.55, 0.4, 0.25, 1.0)
    return (
        Shape(Box((ox, oy, FLOOR / 2)), Pose([0, 0, FLOOR / 2]), colour),
        Shape(Box((WALL / 2, oy, h)), Pose([cx + WALL / 2, 0, FLOOR + h]), colour),
        Shape(Box((WALL / 2, oy, h)), Pose([-cx - WALL / 2, 0, FLOOR + h]), colour),
        Shape(Box((cx, WALL / 2, h)), Pose([0, cy + WALL / 2, FLOOR + h]), colour),
        Shape(Box((cx, WALL / 2, h)), Pose([0, -cy - WALL / 2, FLOOR + h]), colour),
    )


@TASKS.register_class
class PutBottle(Placing):
    name = "put_bottle"
    instruction = "put the bottle into the shelf"
    horizon = 120
    # the grip at the grasp; the rim or the floor meeting the base shows as shear
    decision_events = ("grasp", "touch_onset", "shear")
    place_tolerance = (0.01, 0.05)
    # the camera's estimate of the shelf is off by 2 cm in depth (its x), per episode
    perception = Perception(bodies={"shelf": BodyError(position_std=(0.02, 0.0, 0.0))})
    # A rigid-body pinch of a cylinder creeps under load well above the static
    # m g / (2 mu) = 2.5 N per pad: at 15 N it slides ~1 mm per step in all three engines,
    # at 30 N not at all. The reference's grip (8x statics) creeps ~2 cm over the carry in
    # PyBullet and PhysX and more in MuJoCo; the expert's is sized by the measurement.
    grip_force = 12.0
    expert_grip_force = 30.0
    reference_grip_force = 20.0

    def sample(self, rng: np.random.Generator) -> dict:
        return {"shelf_x": float(SHELF_X + rng.uniform(-0.05, 0.05)),
                "bottle_y": float(rng.uniform(-0.03, 0.03)),
                "grasp_height": float(rng.uniform(0.11, 0.12))}

    def scene(self, params: dict) -> Scene:
        shelf = Body("shelf", shelf_shapes(), Pose([params["shelf_x"], 0.0, 0.0]))
        bottle = Body("object", (Shape(Cylinder(RADIUS, HEIGHT), rgba=(0.2, 0.6, 0.3, 1.0)),),
                      self.scene_pose(params), mass=MASS, friction=0.6)
        return Scene(bodies=(TABLE, shelf, bottle))

    def object_half_width(self, params: dict) -> float:
        return RADIUS

    def base_offset(self, params: dict) -> float:
        return HEIGHT / 2

    def grasp_pose(self, params: dict) -> Pose:
        return Pose([BOTTLE_X, params["bottle_y"], params["grasp_height"]], DOWN.as_quat())

    def scene_pose(self, params: dict) -> Pose:
        return Pose([BOTTLE_X, params["bottle_y"], HEIGHT / 2 + 0.001])

    def spot(self, params: dict) -> Spot:
        return Spot(np.array([params["shelf_x"], 0.0, FLOOR]), carry_height=CARRY)

    def believed_spot(self, ep: Episode, belief: SceneEstimate, rng: np.random.Generator
                      ) -> Spot:
        # the cavity's floor centre in the estimated shelf (its frame: on the table under
        # the cavity's centre)
        return Spot(belief.poses["shelf"].apply([0.0, 0.0, FLOOR]), carry_height=CARRY)
