"""The tasks, written once against the adapter contract (see ../shared/design/TASKS.md)."""

from harness.registry import Registry

TASKS = Registry("task", {
    "lift_bottle": "harness.tasks.lift_bottle:LiftBottle",
    "pull_out_key": "harness.tasks.pull_out_key:PullOutKey",
    "lift_can": "harness.tasks.lift_can:LiftCan",
    "insert_tube": "harness.tasks.insert_tube:InsertTube",
    "insert_HDMI": "harness.tasks.insert_hdmi:InsertHDMI",
    "insert_hole": "harness.tasks.insert_hole:InsertHole",
    "grasp_classify": "harness.tasks.grasp_classify:GraspClassify",
    "put_bottle": "harness.tasks.put_bottle:PutBottle",
    "lift_bottle_physical": "harness.tasks.lift_bottle_physical:LiftBottlePhysical",
    "wipe_board": "harness.tasks.wipe_board:WipeBoard",
})
