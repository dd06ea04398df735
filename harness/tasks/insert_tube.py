"""insert_tube: insert a held test tube into a tight hole in a surface inclined 30 degrees.

Description:
    A block whose top face is inclined 30 deg has a square hole of 2.05 cm side. The
    pre-phase closes the gripper on a 2.0 cm test tube and brings its tip 2.5 cm above the
    hole along the hole's axis, with a small lateral approach offset. The policy must centre
    the tube on the hole and advance it along the axis.
Randomisations:
    slot x +-5 mm, y +-10 mm; approach offset 1-4 mm in the hole's x and y, random signs.
Success conditions:
    tube tip more than 3 cm past the hole's entrance, lateral error under 5 mm (absolute
    value; UniVTAC's code forgot it), tilt to the hole axis under 15 deg, in-hand slip under
    3 cm. Unsafe: slip > 3 cm, tube dropped, press > 8 mm.

Deviations from UniVTAC, for a rigid-body port: the hole is square (a 2.05 cm square
around a 2.0 cm round tube; primitives only, the same in all three engines) with a 1.5 mm
chamfer; the tube is flat-bottomed, because a rigid hemispherical bottom funnels any offset
under ~9 mm into the hole and makes the approach offset meaningless (measured: 87% of
straight pushes went in with 4 mm of aim error); the tube is grasped in the pre-phase by
closing on it in place rather than by a pick from a rack.
What touch reveals here: edge contact. A tube that lands on the hole's rim is pushed back
along the pads (shear) and tilted in the grasp (twist), on the side of the offset.
The bounded correction touch could make: at the rim contact (a shear event), one chunk
across the hole's plane or a turn about the tip, on the side the shear says; the reference
then centres and pushes on from the moved state (tests/test_touch_corrections.py).
"""

from __future__ import annotations

import numpy as np

from harness.tasks import TASKS
from harness.tasks.insertion import Insertion, InsertionSpec

TUBE_RADIUS = 0.010
INCLINE = np.deg2rad(30.0)

SPEC = InsertionSpec(
    peg_length=0.10, peg_half_width=(TUBE_RADIUS, TUBE_RADIUS), round_peg=True,
    hole_half=(0.01025, 0.01025), chamfer=0.0015, grasp_from_top=0.025,
    approach_height=0.025, target_depth=0.045, success_depth=0.03)


@TASKS.register_class
class InsertTube(Insertion):
    name = "insert_tube"
    instruction = "insert the test tube into the hole"
    horizon = 80
    slip_limit = 0.03
    spec = SPEC

    def sample(self, rng: np.random.Generator) -> dict:
        signs = rng.choice([-1.0, 1.0], size=2)
        offset = signs * rng.uniform(0.001, 0.004, size=2)
        return {"slot_x": float(rng.uniform(-0.005, 0.005)),
                "slot_y": float(rng.uniform(-0.01, 0.01)),
                "offset_x": float(offset[0]), "offset_y": float(offset[1]),
                "incline": float(INCLINE)}
