"""A fingerprint of the code that makes rollouts: cached rollout data (branch groups, the
reference's matched episodes) is keyed by it, so changing a task, a reference script, an
adapter or the tactile model never reuses data that the old code made."""

from __future__ import annotations

import hashlib
from functools import lru_cache
from pathlib import Path

import harness

ROOT = Path(harness.__file__).resolve().parent.parent
# What a rollout's outcome depends on (the commands, reports and methods do not change it;
# a method's own code is part of its own cache keys where it matters).
ROLLOUT_CODE = ("adapters", "harness/kernel", "harness/tactile", "harness/tasks",
                "harness/runtime", "harness/policies.py")
# ... but not these, which only report and record (a log line must not void the caches)
NOT_ROLLOUT_CODE = {"harness/runtime/progress.py", "harness/runtime/tracking.py",
                    "harness/runtime/journal.py"}


@lru_cache(maxsize=1)
def rollout_code_fingerprint() -> str:
    h = hashlib.sha1()
    for part in ROLLOUT_CODE:
        path = ROOT / part
        files = sorted(path.rglob("*.py")) if path.is_dir() else [path]
        for f in files:
            if f.relative_to(ROOT).as_posix() in NOT_ROLLOUT_CODE:
                continue
            h.update(str(f.relative_to(ROOT)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]
