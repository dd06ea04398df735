"""insert_HDMI: seat a held HDMI plug in a fixed socket with a tight clearance.

Description:
    A socket (a block with a 14.8 x 5.3 mm rectangular opening, 1.25 mm chamfer) is fixed
    on the table. The pre-phase closes the gripper on the housing (21 x 12 mm) of a plug
    whose connector is 14 x 4.5 mm and 15 mm long; the plug sits in the pads tilted by the
    grasp pitch, and brings the plug's tip 2 cm above the opening with a
    pre-insertion offset. The policy must straighten the plug, centre it and push it home.
Randomisations:
    socket x/y +-5 mm; grasp pitch +-10 deg (the plug's tilt in the hand, about the pads'
    closing axis); pre-insertion offset +-5 mm in x and y.
Success conditions:
    plug seated: tip 10 mm or more past the entrance, lateral error under 5 mm, tilt to the
    socket axis under 15 deg, in-hand slip under 3 cm. Unsafe: slip > 3 cm, plug dropped,
    press > 8 mm.

Deviations from UniVTAC, for a rigid-body port: plug and housing are two boxes, the socket
a through-opening of 0.4 mm clearance per side with a 1.25 mm chamfer (primitives only, the
same in all three engines); "fully down" is the
connector's 10 mm engagement, as the socket has no floor; the plug is grasped in place.
What touch reveals here: the plug's tilt in the hand (the contact patch is turned on both
pads; the camera sees the plug only edge-on) and edge contact at the socket's rim.
The bounded correction touch could make: at the grasp, where the pads feel the plug's tilt
(the contact patch turned on both gels), one chunk of a turn in the pads' plane (+dpitch or
-dpitch, against the tilt); the reference aligns and pushes on from there, and never pulls
a plug back once it is in (tests/test_touch_corrections.py). A plug on the rim beside the
opening would need a shift of 1-3 mm across, far below one chunk of the shared residual
size (8 x 7.5 mm); the reference's centring would also undo it. This is why this task
gains little here.
"""

from __future__ import annotations

import numpy as np

from harness.tasks import TASKS
from harness.tasks.insertion import Insertion, InsertionSpec, insertion_perception

SPEC = InsertionSpec(
    peg_length=0.045, peg_half_width=(0.007, 0.00225), round_peg=False,
    housing=(0.0105, 0.006, 0.03), hole_half=(0.0074, 0.00265), chamfer=0.00125,
    grasp_from_top=0.015,
    approach_height=0.02, target_depth=0.013, success_depth=0.010,
    grip_force=15.0, peg_mass=0.02, pre_grasp_gap=0.001, hole_centre=(0.55, 0.0, 0.06),
    block_half=0.03, block_depth=0.04, expert_speed=0.003, reference_speed=0.005,
    peg_rgba=(0.15, 0.15, 0.15, 1.0))


@TASKS.register_class
class InsertHDMI(Insertion):
    name = "insert_HDMI"
    instruction = "plug the HDMI cable into the socket"
    horizon = 80
    slip_limit = 0.03
    spec = SPEC
    # the socket is large and high-contrast in the image (1 mm); the plug's tilt in the
    # hand is seen edge-on, to 1 degree
    perception = insertion_perception(hole_std=0.001, peg_pitch_std=np.deg2rad(1.0))

    def sample(self, rng: np.random.Generator) -> dict:
        return {"slot_x": float(rng.uniform(-0.005, 0.005)),
                "slot_y": float(rng.uniform(-0.005, 0.005)),
                "offset_x": float(rng.uniform(-0.005, 0.005)),
                "offset_y": float(rng.uniform(-0.005, 0.005)),
                "pitch": float(np.deg2rad(rng.uniform(-10.0, 10.0)))}
