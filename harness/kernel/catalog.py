"""The registries of what a run is made of, filled by discovery (harness.kernel.registry).

- SIMS: every package under adapters/ registers its adapter ("module:Class") and its engine
  settings dataclass in its `__init__` (which must not import the engine).
- METHODS: every module or package under methods/ registers its method the same way.
- BASES: every module or package under harness/bases/ registers its frozen base.

Tasks register in harness.tasks (the domain); the kernel names adapters, methods and bases
only as strings, so it imports none of them.
"""

from __future__ import annotations

import os

from harness.kernel.registry import Registry

# MuJoCo picks its GL backend when it is first imported, by whichever package imports it
# first (ManiSkill3 does too): headless EGL through Mesa, set before any of them loads.
os.environ.setdefault("MUJOCO_GL", "egl")

SIMS = Registry("sim", discover="adapters")
METHODS = Registry("method", discover="methods")
BASES = Registry("base", discover="harness.bases")
