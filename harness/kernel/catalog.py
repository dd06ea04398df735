"""The registries of what a run is made of, filled by discovery (harness.kernel.registry).

- SIMS: every package under adapters/ registers its adapter ("module:Class") and its engine
  settings dataclass in its `__init__` (which must not import the engine).
- METHODS: every module or package under methods/ registers its method the same way.

Tasks register in harness.tasks (the domain) and base policies in harness.runtime.bases;
the kernel names adapters and methods only as strings, so it imports neither.
"""

from __future__ import annotations

import os

from harness.kernel.registry import Registry

# MuJoCo picks its GL backend when it is first imported, by whichever package imports it
# first (ManiSkill3 does too): headless EGL through Mesa, set before any of them loads.
os.environ.setdefault("MUJOCO_GL", "egl")

SIMS = Registry("sim", discover="adapters")
METHODS = Registry("method", discover="methods")
