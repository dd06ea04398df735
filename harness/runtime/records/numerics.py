"""What decides the last bits of a run's arithmetic, recorded with every run.

numpy, torch and OpenBLAS pick their kernels by CPU feature (AVX-512 or not, the BLAS core
type), and contact-rich physics turns a last-bit difference into another episode. Two runs
can be identical episode for episode only if these agree; `harness compare` says so when
they do not, and its verdicts (statistical) are what to read then.

Portable mode pins that choice instead of recording it: HARNESS_PORTABLE=<level> (the
`harness` command sets it from `portable=<level>`; `harness benchmark` by default) makes
numpy, torch (ATen and MKL, oneDNN), OpenBLAS and numba use the kernels of one x86-64
level whatever the machine has beyond it, in the process and in every worker it starts
(they inherit the environment). `harness/__init__.py` applies it before numpy is
imported: a process that imported numpy first cannot be pinned, and the fingerprint says
so (`portable`: "failed").
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
from functools import lru_cache
from importlib import metadata
from pathlib import Path

from harness.portable import PORTABLE_LEVELS, PORTABLE_VARIABLE, portable_environment

__all__ = ["PORTABLE_LEVELS", "PORTABLE_VARIABLE", "numerics_fingerprint", "numerics_id",
           "numerics_differences", "portable_environment", "portable_mismatch"]

# Libraries whose versions change numerics; their versions are read without importing them.
LIBRARIES = ("numpy", "scipy", "torch", "opencv-python", "pybullet", "mujoco", "sapien",
             "numba")


def _portable_state() -> str:
    """The pinned level, "off", or "failed": numpy or torch still use a feature above it
    (they were imported before the pins)."""
    level = os.environ.get(PORTABLE_VARIABLE)
    if not level:
        return "off"
    import numpy as np
    import torch

    features = np.core._multiarray_umath.__cpu_features__
    pins = PORTABLE_LEVELS.get(level, {})
    leaked = [f for f in pins.get("NPY_DISABLE_CPU_FEATURES", "").split() if features.get(f)]
    torch_level = torch.backends.cpu.get_cpu_capability().lower()
    if leaked or torch_level != pins.get("ATEN_CPU_CAPABILITY", torch_level):
        return "failed"
    return level


def portable_mismatch(wanted: str) -> str | None:
    """Why this process may not run a run configured `portable=wanted` (a run resumed
    without its pins, or pinned too late, would mix numerics), or None."""
    state = _portable_state()
    if state != wanted:
        return (
            f"the run is portable={wanted} but this process is {state}"
            + (" (numpy or torch was imported before harness: start it with the "
               f"environment variable {PORTABLE_VARIABLE}={wanted})" if state == "failed"
               else f": run it with portable={wanted}"))
    return None


def _version(dist: str) -> str:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "absent"


def _cpu_model() -> str:
    info = Path("/proc/cpuinfo")
    if info.exists():
        for line in info.read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or "unknown"


def numerics_fingerprint() -> dict[str, str]:
    """This process's numerics: CPU, the SIMD features numpy dispatches to, torch's CPU
    capability, the BLAS and its core type, and the libraries' versions (read once: a
    run asks for its tags and again for its summary)."""
    return dict(_fingerprint())


@lru_cache(maxsize=1)
def _fingerprint() -> tuple[tuple[str, str], ...]:
    import numpy as np
    import torch
    from threadpoolctl import threadpool_info

    umath = np.core._multiarray_umath
    features = umath.__cpu_features__
    simd = [f for f in (*umath.__cpu_baseline__, *umath.__cpu_dispatch__) if features.get(f)]
    blas = sorted(f"{i['internal_api']} {i.get('version')} {i.get('architecture')}"
                  for i in threadpool_info() if i.get("user_api") == "blas")
    out = {"cpu": _cpu_model(), "machine": platform.machine(),
           "numpy_simd": " ".join(simd), "torch_cpu": torch.backends.cpu.get_cpu_capability(),
           "blas": "; ".join(blas) or "none", "portable": _portable_state(),
           "numba_cpu": os.environ.get("NUMBA_CPU_NAME", "host")}
    out.update({f"version/{d}": _version(d) for d in LIBRARIES})
    return tuple(out.items())


def numerics_id(fingerprint: dict[str, str]) -> str:
    """A short digest of what decides the bits (the CPU's name left out: two machines of
    other names but the same features and libraries compute alike)."""
    kept = {k: v for k, v in fingerprint.items() if k != "cpu"}
    return hashlib.sha256(json.dumps(kept, sort_keys=True).encode()).hexdigest()[:12]


def numerics_differences(a: dict[str, str] | None, b: dict[str, str] | None) -> list[str]:
    """The keys that decide the bits and differ between two fingerprints ([] when either
    is unknown: a run from before they were recorded)."""
    if not a or not b:
        return []
    return sorted(k for k in set(a) | set(b) if k != "cpu" and a.get(k) != b.get(k))
