"""Measurement procedures shared by the tests, the report commands and the benchmarks: one
procedure each, so a reported figure is the tested one. `adapter` measures a simulator
adapter (restore error, speed), `probe` is the scripted press-and-drag every tactile check
uses, `tactile` measures the tactile signal (texture, slip lead, cost)."""
