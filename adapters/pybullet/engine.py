"""The pybullet module, imported without its banner.

pybullet's C extension writes "pybullet build time: ..." to the process's stderr when it
is imported: once per worker process, into every run's log. Imported here with file
descriptor 2 pointed at /dev/null for that moment (an import error still surfaces: it is
raised after stderr is back)."""

from __future__ import annotations

import os
import sys


def _import_quietly():
    sys.stderr.flush()
    saved = os.dup(2)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        import pybullet
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)
    return pybullet


pb = _import_quietly()
