"""Portable mode: one x86-64 level's kernels in numpy, torch (ATen, MKL, oneDNN), OpenBLAS
and numba, whatever the machine has beyond it. Contact-rich episodes turn a last-bit
difference into another episode, and these libraries pick kernels by CPU feature (AVX-512
or not), so only pinned runs are identical between machines of different features.

`harness/__init__.py` calls apply_portable() before anything imports numpy; every worker
a pinned process starts inherits its environment. Kept apart from the runtime (no import
but the standard library's): it must run first. What a run recorded is in
harness.runtime.records.numerics.
"""

from __future__ import annotations

import os
import sys

_AVX512 = ("AVX512F AVX512CD AVX512_KNL AVX512_KNM AVX512_SKX AVX512_CLX AVX512_CNL "
           "AVX512_ICL AVX512_SPR")
# level: the environment that pins every library to it. x86-64-v3 is AVX2 + FMA (every
# x86-64 machine of the last decade); x86-64-v2 is SSE4.2, for machines without AVX2 (and
# to show the pinning on a machine that has no AVX-512 to turn off).
PORTABLE_LEVELS: dict[str, dict[str, str]] = {
    "x86-64-v3": {"NPY_DISABLE_CPU_FEATURES": _AVX512, "ATEN_CPU_CAPABILITY": "avx2",
                  "MKL_CBWR": "AVX2", "MKL_ENABLE_INSTRUCTIONS": "AVX2",
                  "ONEDNN_MAX_CPU_ISA": "AVX2", "OPENBLAS_CORETYPE": "Haswell",
                  "NUMBA_CPU_NAME": "haswell"},
    "x86-64-v2": {"NPY_DISABLE_CPU_FEATURES": "AVX F16C FMA3 AVX2 " + _AVX512,
                  "ATEN_CPU_CAPABILITY": "default", "MKL_CBWR": "SSE4_2",
                  "MKL_ENABLE_INSTRUCTIONS": "SSE4_2", "ONEDNN_MAX_CPU_ISA": "SSE41",
                  "OPENBLAS_CORETYPE": "Nehalem", "NUMBA_CPU_NAME": "nehalem"},
}
PORTABLE_VARIABLE = "HARNESS_PORTABLE"


def portable_environment(level: str) -> dict[str, str]:
    """The environment variables of portable mode at `level` (HARNESS_PORTABLE included)."""
    if level not in PORTABLE_LEVELS:
        raise ValueError(f"portable level {level!r} is not one of: "
                         f"{', '.join(PORTABLE_LEVELS)} (or off)")
    return {PORTABLE_VARIABLE: level, **PORTABLE_LEVELS[level]}


def apply_portable(environ=os.environ, argv: list[str] | None = None) -> str | None:
    """Pin this process (and what it starts) if HARNESS_PORTABLE, or a `portable=<level>`
    argument of the harness command, asks for it; the level, or None. Called by
    harness/__init__.py, before anything imports numpy."""
    level = environ.get(PORTABLE_VARIABLE)
    for arg in argv if argv is not None else sys.argv[1:]:
        if arg.startswith("portable="):
            level = arg.partition("=")[2]
    if not level or level == "off":
        environ.pop(PORTABLE_VARIABLE, None)
        return None
    if level not in PORTABLE_LEVELS:
        return None  # the command's own validation names the bad level
    environ.update(portable_environment(level))
    return level
