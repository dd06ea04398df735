"""How far each task's start moved when the reset IK changed (commit 8526128): per task,
over 20 evaluation starts, the old IK's pose residual (what the new one removes), how far
the grasp frame moved and the largest joint change.

    python scripts/ik_start_shift.py SIM [TASK ...]

The old IK is reproduced here: the drive's damped law, 100 iterations from rest.
"""

from __future__ import annotations

import sys

import numpy as np

from harness.kernel import sim as sim_module
from harness.kernel.geometry import norm
from harness.kernel.robot import (
    ARM_LOWER,
    ARM_REST,
    ARM_UPPER,
    dls_joint_step,
    pose_error_vector,
    reset_ik,
)
from harness.kernel.types import GRIPPER_MAX
from harness.runtime.episode.protocol import eval_seed, load_realism, realism_of_task
from harness.runtime.episode.simulator import make_sim
from harness.tasks import TASKS

STARTS = 20


def old_ik(at, target) -> np.ndarray:
    q = ARM_REST.copy()
    for _ in range(100):
        ee, jacobian = at(q)
        err = pose_error_vector(target, ee)
        if norm(err) < 1e-7:
            break
        q = np.clip(q + dls_joint_step(jacobian(), err, q), ARM_LOWER, ARM_UPPER)
    return q


def grasp_targets(sim, task) -> list:
    """The grasp poses the task's resets ask for, on its first STARTS evaluation seeds."""
    asked = []
    reset_robot = sim_module.SimAdapter.reset_robot

    def recorded(self, ee_pose, opening=GRIPPER_MAX):
        asked.append(ee_pose)
        return reset_robot(self, ee_pose, opening)

    sim_module.SimAdapter.reset_robot = recorded
    try:
        for i in range(STARTS):
            task.reset(sim, eval_seed(0, i))
    finally:
        sim_module.SimAdapter.reset_robot = reset_robot
    return asked


def main() -> None:
    name, tasks = sys.argv[1], sys.argv[2:] or TASKS.names()
    for t in tasks:
        sim = make_sim(name, realism=load_realism(realism_of_task(t)))
        residual, moved, joints = [], [], []
        targets = grasp_targets(sim, TASKS.get(t)())
        with sim._kinematics() as at:
            for target in targets:
                q_old, (q_new, _) = old_ik(at, target), reset_ik(at, target)
                ee_old, ee_new = at(q_old)[0], at(q_new)[0]
                residual.append(norm(pose_error_vector(target, ee_old)))
                moved.append(1e6 * norm(ee_old.p - ee_new.p))
                joints.append(float(np.abs(q_new - q_old).max()))
        sim.close()
        print(f"{name} {t:22s} old residual median {np.median(residual):.1e} "
              f"max {max(residual):.1e} | grasp moved median {np.median(moved):.1f} um "
              f"max {max(moved):.1f} um | joint change median {np.median(joints):.1e} "
              f"max {max(joints):.1e} rad")


if __name__ == "__main__":
    main()
