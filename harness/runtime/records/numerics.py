"""What decides the last bits of a run's arithmetic, recorded with every run.

numpy, torch and OpenBLAS pick their kernels by CPU feature (AVX-512 or not, the BLAS core
type), and contact-rich physics turns a last-bit difference into another episode. Two runs
can be identical episode for episode only if these agree; `harness compare` says so when
they do not, and its verdicts (statistical) are what to read then.
"""

from __future__ import annotations

import hashlib
import json
import platform
from functools import lru_cache
from importlib import metadata
from pathlib import Path

# Libraries whose versions change numerics; their versions are read without importing them.
LIBRARIES = ("numpy", "scipy", "torch", "opencv-python", "pybullet", "mujoco", "sapien",
             "numba")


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
           "blas": "; ".join(blas) or "none"}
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
