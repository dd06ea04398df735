# SAPIEN 3 (the engine under ManiSkill3), CPU PhysX, ManiSkill3's Panda.
name: maniskill
control_hz: 20.0
engine: {}   # see adapters/maniskill/adapter.py DEFAULT_ENGINE
