"""Realism profiles: how far the simulated robot is made to behave like the real one.

The physical suite runs its tasks with the paper's physical-robot conditions
(the paper's Supplementary, physical setup): 10 Hz control, 30 Hz sensing, actuation
latency and sensor noise. A profile is plain data (suites/realism/*.yaml, the Hydra group
`realism`, loaded by harness.runtime.episode.protocol); `adapter_config` turns it into the
adapter's settings and `sensor_noise` into the tactile model's, which is where every effect
is implemented, once for all simulators:

- the engine ticks at the sensing rate, and each policy action is spread over
  sensing_hz / control_hz ticks (a zero-order hold of the command, split evenly);
- latency delays every tick's command by latency ticks (rounded to whole sensing periods);
- the tactile images and markers carry seeded noise, and the policy sees the end effector's
  position with seeded noise (tasks judge on the true state).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from harness.kernel.sim import Actuation, AdapterConfig


@dataclass(frozen=True)
class RealismProfile:
    name: str = "nominal"
    control_hz: float | None = None  # None: the simulator config's control rate
    sensing_hz: float | None = None  # None: sensing at the control rate
    latency_s: float = 0.0
    ee_noise_m: float = 0.0  # std of the perceived end-effector position
    tactile_image_noise: float = 0.0  # std of image noise, 0..255 units
    marker_noise_px: float = 0.0  # std of tracked marker positions, pixels

    def __post_init__(self) -> None:
        for key in ("control_hz", "sensing_hz"):
            v = getattr(self, key)
            if v is not None and v <= 0:
                raise ValueError(f"realism {key} must be > 0 or null, got {v}")
        for key in ("latency_s", "ee_noise_m", "tactile_image_noise", "marker_noise_px"):
            if getattr(self, key) < 0:
                raise ValueError(f"realism {key} must be >= 0, got {getattr(self, key)}")
        if self.control_hz and self.sensing_hz:
            ratio = self.sensing_hz / self.control_hz
            if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
                raise ValueError(f"realism sensing_hz ({self.sensing_hz}) must be a whole "
                                 f"multiple of control_hz ({self.control_hz})")

    @staticmethod
    def from_dict(d: dict[str, Any] | None) -> "RealismProfile":
        if not d:
            return RealismProfile()
        known = set(RealismProfile.__dataclass_fields__)
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"realism: unknown keys {unknown}; valid: {sorted(known)}")
        return RealismProfile(**d)

    def adapter_config(self, sim_control_hz: float, engine: dict[str, Any]) -> AdapterConfig:
        control = self.control_hz or sim_control_hz
        sensing = self.sensing_hz or control
        ticks = int(round(sensing / control))
        actuation = Actuation(ticks_per_action=ticks,
                              latency_ticks=int(round(self.latency_s * sensing)),
                              ee_noise_m=self.ee_noise_m)
        return AdapterConfig(control_hz=sensing, engine=dict(engine), actuation=actuation)

    def sensor_noise(self) -> dict[str, float]:
        """The tactile model's noise settings under this profile."""
        return {"noise_std": self.tactile_image_noise, "marker_noise_px": self.marker_noise_px}
