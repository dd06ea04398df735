"""grasp_classify: feel whether the grasped block is rough or smooth and put it on the
matching pad.

Description:
    A square prism stands on the table between two goal pads (red for rough, blue for
    smooth). Rough and smooth prisms look the same to the cameras: the same size, colour and
    friction; only their surface relief differs (0.3 mm ridges at a 2 mm pitch, or none).
    The pre-phase closes the gripper on it. The policy must lift it, carry it to its class's
    pad and set it down.
Randomisations:
    texture rough/smooth 50/50; prism x +-2 cm, y +-2 cm, yaw +-10 deg; the pads' y +-2 cm.
Success conditions:
    the prism resting on its class's pad: base within 2 cm of the pad's centre in x and y
    and within 1 cm of its top, tilt under 15 deg, released and still. Unsafe: dropped away
    from a pad, slip > 4 cm, press > 8 mm.

Deviations from UniVTAC, for a rigid-body port: one prism per episode (UniVTAC shows two
look-alike objects; the choice here is only which pad); the texture is the tactile model's
relief, not a mesh (rigid contact would not resolve 0.3 mm ridges the same in three engines).
What touch reveals here: the texture, which is the task: the reference cannot see it, and
its failure mode is the wrong pad.

The reference, as the closed-loop visual policy it stands for: at every decision it heads
for the pad on the side the block has already been carried to (more than COMMIT_M across
from where it stood), and only while the block is still over its start does it follow its
first guess, a coin flip (the texture is not in the image). So a change of the block's
position changes its next actions. The bounded correction touch could make: at the grasp,
when the pads feel ridges or none (the marker field's divergence differs by class), one
chunk of +dy or -dy towards the class's pad; the reference then carries it there itself
(tests/test_touch_corrections.py).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from harness.kernel.geometry import Pose
from harness.kernel.scene import Body, Box, Scene, Shape, TactileTexture
from harness.tasks import TASKS
from harness.tasks.base import TABLE, Episode
from harness.tasks.perception import Perception, SceneEstimate
from harness.tasks.placing import Placing, Spot

HALF = 0.02  # the prism's half width (4 cm square)
HEIGHT = 0.08
MASS = 0.12
PAD_HALF, PAD_THICK = 0.04, 0.002
PAD_Y = 0.15
ROUGH = TactileTexture("ridges", pitch_mm=2.0, amplitude_mm=0.3)
COLOURS = {"rough": (0.8, 0.2, 0.2, 1.0), "smooth": (0.2, 0.3, 0.8, 1.0)}
DOWN = Rotation.from_euler("x", np.pi)  # grasp frame pointing down, pads closing along y
COMMIT_M = 0.02  # m across from the start past which the reference goes to that side's pad


@TASKS.register_class
class GraspClassify(Placing):
    name = "grasp_classify"
    instruction = "put the rough block on the red pad and the smooth block on the blue pad"
    horizon = 100
    # the texture is felt at the grasp, before the carry has chosen a side
    decision_events = ("grasp",)
    perception = Perception(unseen=("texture",))  # rough and smooth look the same

    def sample(self, rng: np.random.Generator) -> dict:
        return {"rough": bool(rng.random() < 0.5),
                "x": float(0.5 + rng.uniform(-0.02, 0.02)),
                "y": float(rng.uniform(-0.02, 0.02)),
                "yaw": float(np.deg2rad(rng.uniform(-10.0, 10.0))),
                "pad_dy": float(rng.uniform(-0.02, 0.02)),
                # which side the rough pad is on: fixed here, so the class decides the side
                }

    def pad_centre(self, params: dict, cls: str) -> np.ndarray:
        side = 1.0 if cls == "rough" else -1.0
        return np.array([0.5, side * PAD_Y + params["pad_dy"], PAD_THICK * 2])

    def scene(self, params: dict) -> Scene:
        pads = tuple(Body(f"pad_{cls}", (Shape(Box((PAD_HALF, PAD_HALF, PAD_THICK)),
                                               rgba=COLOURS[cls]),),
                          Pose(self.pad_centre(params, cls) - [0, 0, PAD_THICK]))
                     for cls in ("rough", "smooth"))
        prism = Body("object", (Shape(Box((HALF, HALF, HEIGHT / 2)), rgba=(0.85, 0.8, 0.6, 1.0)),),
                     self.scene_pose(params), mass=MASS, friction=0.6,
                     texture=ROUGH if params["rough"] else None)
        return Scene(bodies=(TABLE, *pads, prism))

    def object_half_width(self, params: dict) -> float:
        return HALF

    def base_offset(self, params: dict) -> float:
        return HEIGHT / 2

    def grasp_pose(self, params: dict) -> Pose:
        rot = Rotation.from_euler("z", params["yaw"]) * DOWN
        return Pose([params["x"], params["y"], HEIGHT * 0.6], rot.as_quat())

    def scene_pose(self, params: dict) -> Pose:
        return Pose.from_euler([params["x"], params["y"], HEIGHT / 2 + 0.001],
                               [0.0, 0.0, params["yaw"]])

    def spot(self, params: dict) -> Spot:
        return Spot(self.pad_centre(params, "rough" if params["rough"] else "smooth"),
                    carry_height=0.05)

    def believed_spot(self, ep: Episode, belief: SceneEstimate, rng: np.random.Generator
                      ) -> Spot:
        # Contact-blind: the texture is not in the image, so the first guess is a coin flip.
        return self._believed_pad(belief, "rough" if rng.random() < 0.5 else "smooth")

    def _believed_pad(self, belief: SceneEstimate, cls: str) -> Spot:
        # a pad's top centre in its estimated frame (the body is PAD_THICK below it)
        return Spot(belief.poses[f"pad_{cls}"].apply([0.0, 0.0, PAD_THICK]), carry_height=0.05)

    def revise_spot(self, belief: SceneEstimate, spot: Spot, base_now: np.ndarray) -> Spot:
        across = float(base_now[1] - belief.poses["object"].p[1])  # from where it stood
        if abs(across) <= COMMIT_M:
            return spot
        return self._believed_pad(belief, "rough" if across > 0 else "smooth")  # rough: +y
