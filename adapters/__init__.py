"""Simulator adapters behind one contract (adapters/base.py). Resolved lazily by name."""

from harness.registry import Registry

ADAPTERS = Registry("sim", {
    "pybullet": "adapters.pybullet.adapter:PyBulletAdapter",
})
