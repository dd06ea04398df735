"""insert_hole (physical suite): re-orient a vertically held tube to a hole slanted +-30 deg
and insert it.

Description:
    A block whose top face is inclined +30 or -30 deg (about the pads' closing axis) has a
    2.2 cm square hole with a 2 mm chamfer. The pre-phase closes the gripper on a 2.0 cm
    tube held vertically, its tip 3 cm above the hole's entrance along the hole's axis. The
    policy must turn the tube to the hole's angle, centre it and push it in.
Randomisations:
    slot x +-2 cm, y +-3 cm; incline sign +-; approach offset 1-4 mm in the hole's x and y.
Success conditions:
    tip more than 4 cm past the entrance, tube axis aligned with the hole axis (dot > 0.99),
    lateral error under 5 mm, in-hand slip under 4 cm. Unsafe: slip > 4 cm, tube dropped,
    press > 8 mm.

Deviations from the paper's physical task, for a rigid-body port: the turn to the hole's
angle is done by the wrist about the pads' closing axis, the axis an in-hand pivot would
turn about; an in-hand pivot pushed against the surface is not used, because rigid-body
torsional friction (the only thing holding a pivoted tube) creeps differently in the three
engines (see adapters/robosuite torsion_scale). The hole is square (primitives only).
What touch reveals here: edge contact on the rim when the camera's estimate of the slot
(which moves +-2/+-3 cm here) is off.
"""

from __future__ import annotations

import numpy as np

from harness.tasks import TASKS
from harness.tasks.insertion import Insertion, InsertionSpec, insertion_perception

INCLINE = np.deg2rad(30.0)

SPEC = InsertionSpec(
    peg_length=0.12, peg_half_width=(0.010, 0.010), round_peg=True,
    hole_half=(0.0108, 0.0108), chamfer=0.002, grasp_from_top=0.025,
    approach_height=0.03, target_depth=0.055, success_depth=0.04,
    tilt_tol=float(np.arccos(0.99)), hole_centre=(0.60, 0.0, 0.10),
    # a cautious fixed push: at 6 mm per action MuJoCo's soft contacts let 75% of rim
    # landings slide in (PhysX 27%); at 3 mm the engines agree better (55 / 25 / 38 of 40)
    reference_speed=0.003,
    # the pads start 0.5 mm off the tube, so it is caught before it can fall: at the
    # physical profile's 10 Hz a wider gap lets it drop centimetres while they close
    pre_grasp_gap=0.0005)


@TASKS.register_class
class InsertHole(Insertion):
    name = "insert_hole"
    instruction = "insert the tube into the slanted hole"
    horizon = 100
    slip_limit = 0.04
    spec = SPEC
    # the slot moves a lot: the camera's estimate of it is off by 3.5 mm, 2 deg of incline
    perception = insertion_perception(hole_std=0.0035, incline_std=np.deg2rad(2.0))

    def sample(self, rng: np.random.Generator) -> dict:
        signs = rng.choice([-1.0, 1.0], size=3)
        offset = signs[:2] * rng.uniform(0.001, 0.004, size=2)
        incline = float(signs[2] * INCLINE)
        return {"slot_x": float(rng.uniform(-0.02, 0.02)),
                "slot_y": float(rng.uniform(-0.03, 0.03)),
                "offset_x": float(offset[0]), "offset_y": float(offset[1]),
                "incline": incline, "start_tilt": -incline}
