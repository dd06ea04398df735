"""The gel's force law: how deep a normal load presses into a GelSight-like pad.

Hertz-like, F ~ depth^1.5, calibrated to published GelSight Mini figures (about 0.6 mm at
6 N). Used by the safety check now and by the full tactile model (issue 4) later.
"""

from __future__ import annotations

import numpy as np

CAL_FORCE = 6.0  # N
CAL_DEPTH_MM = 0.6  # mm at CAL_FORCE
GEL_THICKNESS_MM = 4.0


def press_depth_mm(normal_force) -> np.ndarray | float:
    """Indentation (mm) under a normal load (N); 0 at no load. Not clipped to the gel
    thickness, so the safety check can see an over-press (> 8 mm means the load would
    crush through the gel)."""
    f = np.maximum(np.asarray(normal_force, dtype=float), 0.0)
    d = CAL_DEPTH_MM * (f / CAL_FORCE) ** (2.0 / 3.0)
    return float(d) if np.ndim(d) == 0 else d
