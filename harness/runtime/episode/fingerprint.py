"""A fingerprint of the code that makes rollouts: cached rollout data (branch groups, the
reference's matched episodes) is keyed by it, so changing a task, a reference script, an
adapter or the tactile model never reuses data that the old code made."""

from __future__ import annotations

import hashlib
from functools import lru_cache
from pathlib import Path

import harness

ROOT = Path(harness.__file__).resolve().parent.parent
# What a rollout's outcome depends on: the episode and execution rooms, the bases and all
# below them, and the demonstrations' recorder. Not the records room otherwise (a log line
# must not void the caches), the commands, the reports or the methods (a method's own code
# is part of its own cache keys where it matters).
ROLLOUT_CODE = ("adapters", "harness/kernel", "harness/tactile", "harness/tasks",
                "harness/policies.py", "harness/bases", "harness/runtime/episode",
                "harness/runtime/execution", "harness/runtime/records/demos.py")


@lru_cache(maxsize=1)
def rollout_code_fingerprint() -> str:
    h = hashlib.sha1()
    for part in ROLLOUT_CODE:
        path = ROOT / part
        files = sorted(path.rglob("*.py")) if path.is_dir() else [path]
        for f in files:
            h.update(str(f.relative_to(ROOT)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]
