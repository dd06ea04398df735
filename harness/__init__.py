"""Benchmark harness for tactile residual adaptation (ViTaR) across simulators."""

__version__ = "0.1.0"
