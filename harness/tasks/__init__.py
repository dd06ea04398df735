"""The tasks, each one class in one file written against the simulator contract. A task
registers itself with `@TASKS.register_class`; the registry finds the files here by
discovery, so adding a task is one file plus its line in a suite (suites/*.yaml)."""

from harness.kernel.registry import Registry

TASKS = Registry("task", discover="harness.tasks")
