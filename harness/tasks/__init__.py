"""The tasks, written once against the adapter contract (see ../shared/design/TASKS.md)."""

from harness.registry import Registry

TASKS = Registry("task", {
    "lift_can": "harness.tasks.lift_can:LiftCan",
    "insert_tube": "harness.tasks.insert_tube:InsertTube",
})
