"""Each task's frozen reference can be corrected by touch: a bounded residual of the kind
its docstring names, applied for one chunk at a contact event, turns a failing reference
episode into a success, and the reference carries the correction on by itself (it re-decides
from what it sees, as the closed-loop visual policy it stands for)."""

from __future__ import annotations

import numpy as np
import pytest

from harness.bases.scripted import ScriptedReference
from harness.runtime.episode.branches import GroupSpec, collect_group
from harness.runtime.episode.rollout import RolloutConfig
from harness.runtime.episode.simulator import make_sim
from harness.tasks import TASKS
from harness.tasks.base import task_rng
from methods.vitar.dictionary import safety_bounds

FRACTION = 0.25  # ViTaR's default residual size, in units of the safety bound


def residual(coordinate: int, sign: float) -> tuple[float, ...]:
    d = np.zeros(7)
    d[coordinate] = sign * FRACTION * safety_bounds()[coordinate]
    return tuple(d)


@pytest.fixture(scope="module")
def sim():
    s = make_sim("pybullet")
    yield s
    s.close()


def branches_at(sim, task_name: str, seed: int, step: int, residuals):
    task = TASKS.get(task_name)()
    spec = GroupSpec(task_name, 0, seed, tuple(residuals))
    group = collect_group(sim, task, ScriptedReference(), spec, RolloutConfig(), step,
                          "test", 0)
    return [b.success for b in group.branches], task


def test_grasp_classify_wrong_pad_is_fixed_by_one_chunk_towards_the_felt_class(sim):
    # training seeds on which the reference's first guess is the wrong pad
    fixed = 0
    for seed in (1000, 1001, 1002, 1005):
        ok, _ = branches_at(sim, "grasp_classify", seed, 0, [residual(1, +1), residual(1, -1)])
        assert ok[0] is False  # the reference alone puts it on the wrong pad
        rough = TASKS.get("grasp_classify")().sample(
            task_rng("grasp_classify", seed, "reset"))["rough"]
        towards_class = 1 if rough else 2  # +dy leads to the rough pad, -dy to the smooth
        fixed += ok[towards_class]
        assert not ok[3 - towards_class]  # away from the class stays wrong
    assert fixed == 4


@pytest.mark.parametrize("task_name, seeds", [("lift_can", (1001, 1003, 1004, 1005)),
                                              ("lift_bottle", (1000, 1001, 1002, 1005)),
                                              ("lift_bottle_physical", (1000, 1001, 1002))])
def test_a_grip_too_loose_is_fixed_by_one_chunk_of_minus_gripper_at_the_grasp(sim, task_name,
                                                                               seeds):
    """Training seeds on which the reference's grip lets the object go; one chunk of a
    tighter command at the grasp, kept by the reference, carries it through."""
    for seed in seeds:
        ok, _ = branches_at(sim, task_name, seed, 0, [residual(6, -1), residual(6, +1)])
        assert ok == [False, True, False], (task_name, seed)


# (task, training seed, decision step, coordinate, sign): one bounded correction at a
# contact event of the reference's run that turns its failure into a success
AT_CONTACT = [
    ("insert_tube", 1002, 4, 0, -1),  # the rim, felt as shear: the tube moved across
    ("insert_HDMI", 1002, 0, 4, +1),  # the plug's tilt in the hand, felt at the grasp
    ("put_bottle", 1007, 4, 2, -1),  # the bottle loads the pads as it is lifted
    ("pull_out_key", 1022, 11, 2, +1),  # the grip settling on the bow as the key turns
]


@pytest.mark.parametrize("task_name, seed, step, coordinate, sign", AT_CONTACT)
def test_a_bounded_correction_at_a_contact_event_fixes_a_reference_failure(
        sim, task_name, seed, step, coordinate, sign):
    ok, _ = branches_at(sim, task_name, seed, step, [residual(coordinate, sign)])
    assert ok == [False, True]
