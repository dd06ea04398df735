"""Stick-slip shear and twist of the gel's surface, one spring per touching body and pad.

While the object sticks, the gel's surface moves with it: every bit of tangential motion
of the object relative to the pad stretches the spring. The spring's force k_t |s| cannot
exceed friction mu F_n, so once the object slips the shift stops growing and stays at
mu F_n / k_t (saturation); a lighter load lowers the cap, which pulls the shift in. Twist
is the same about the pad normal, with the soft-finger torque limit mu F_n * length.
When a body leaves the pad, its spring relaxes at once. Integrated every control step by
the adapter (tactile/sensor.py), so it never depends on who reads the sensor when.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harness.kernel.types import ContactPatch
from harness.tactile.settings import TactileConfig

DEFAULT_FRICTION = 0.8  # for a toucher the scene does not describe (the robot itself)


@dataclass(frozen=True)
class Spring:
    shift: np.ndarray  # (2,) m, gel surface displacement along the pad's x, y
    twist: float  # rad about the pad normal
    shift_limit: float  # m, mu F_n / k_t at the current load
    twist_limit: float  # rad

    @property
    def utilisation(self) -> float:
        """|shift| / limit: 0 in full stick, 1 when slipping (friction fully used)."""
        return float(np.linalg.norm(self.shift) / self.shift_limit) if self.shift_limit else 0.0


def step_springs(springs: dict[str, Spring], patches: list[ContactPatch],
                 friction: dict[str, float], cfg: TactileConfig) -> dict[str, Spring]:
    """The springs after one control step with these patches (a new dict)."""
    out: dict[str, Spring] = {}
    for p in patches:
        if p.normal_force <= 0.0:
            continue
        mu = friction.get(p.body, DEFAULT_FRICTION)
        s_max = mu * p.normal_force / cfg.shear_stiffness
        t_max = mu * p.normal_force * cfg.torsion_length_m / cfg.twist_stiffness
        prev = springs.get(p.body)
        shift = (prev.shift if prev else np.zeros(2)) + p.motion
        norm = float(np.linalg.norm(shift))
        if norm > s_max:
            shift = shift * (s_max / norm)
        twist = float(np.clip((prev.twist if prev else 0.0) + p.twist, -t_max, t_max))
        out[p.body] = Spring(shift, twist, s_max, t_max)
    return out
