# robosuite 1.5's Panda on MuJoCo 3.3 (robosuite's OSC controller is not used: see README).
name: robosuite
control_hz: 20.0
engine: {}   # see adapters/robosuite/adapter.py DEFAULT_ENGINE
