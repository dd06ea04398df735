"""Simulator adapters behind one contract (adapters/base.py). Resolved lazily by name."""

import os

from harness.registry import Registry

# MuJoCo picks its GL backend when it is first imported, by whichever package imports it
# first (ManiSkill3 does too): headless EGL through Mesa, set before any of them loads.
os.environ.setdefault("MUJOCO_GL", "egl")

ADAPTERS = Registry("sim", {
    "pybullet": "adapters.pybullet.adapter:PyBulletAdapter",
    "maniskill": "adapters.maniskill.adapter:ManiSkillAdapter",
    "robosuite": "adapters.robosuite.adapter:RobosuiteAdapter",
})
