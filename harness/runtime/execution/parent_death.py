"""A process that must not outlive the one that started it (Linux's parent-death signal).

A killed run must not leave its workers going: a worker mid-way through a training job
would otherwise run on for minutes, beside the next run, unseen."""

from __future__ import annotations

import os
import signal

PR_SET_PDEATHSIG = 1


def die_with_parent(sig: int = signal.SIGKILL, parent: int | None = None) -> None:
    """Ask the kernel to send `sig` to this process when its parent dies; if the parent
    (`parent`, the pid expected) is already gone, die now. A no-op where prctl is not."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(PR_SET_PDEATHSIG, sig)
    except (OSError, AttributeError):
        return
    if parent is not None and os.getppid() != parent:  # it died before the call
        os.kill(os.getpid(), sig)
