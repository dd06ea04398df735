# The embedded default simulator.
name: pybullet
control_hz: 20.0
engine: {}   # engine-specific settings; see adapters/pybullet/adapter.py DEFAULT_ENGINE
