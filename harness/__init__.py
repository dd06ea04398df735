"""Benchmark harness for tactile residual adaptation (ViTaR) across simulators."""

from harness.portable import apply_portable

__version__ = "0.1.0"

# portable mode (HARNESS_PORTABLE or portable=<level>) pins numpy's, torch's, the BLAS' and
# numba's kernels before any of them is imported (harness.runtime.records.numerics)
apply_portable()
