"""What a camera-driven policy perceives of the scene besides its own images: every scene
body's pose but the table's, as a camera pose estimator gives it (a few mm and degrees of
error, drawn afresh each step). Non-privileged methods that learn from demonstrations read
it (`Observation.objects()`), as the scripted reference's beliefs are simulated from the
scene; it says nothing a camera could not see (no contact, no force, no hidden state).

The error is a pure function of (task, episode seed, step), so a restored-state branch
sees the same estimate at the same step as the run it branched from.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from harness.kernel.sim import SimAdapter
from harness.tasks.base import TABLE, task_rng

POSITION_STD = 0.002  # m
ANGLE_STD = np.deg2rad(2.0)  # rad


def object_estimate(sim: SimAdapter, task: str, seed: int, step: int) -> np.ndarray:
    """(7 n,) position and unit quaternion (w >= 0) of each of the n bodies, in name order."""
    rng = task_rng(task, seed, "objects", step)
    bodies = sim.state().bodies
    parts = []
    for name in sorted(bodies):
        if name == TABLE.name:
            continue
        pose = bodies[name].pose
        p = pose.p + rng.normal(0.0, POSITION_STD, 3)
        q = (Rotation.from_rotvec(rng.normal(0.0, ANGLE_STD, 3))
             * Rotation.from_quat(pose.q)).as_quat()
        parts += [p, q if q[3] >= 0 else -q]  # one sign per rotation
    return np.concatenate(parts) if parts else np.zeros(0)
