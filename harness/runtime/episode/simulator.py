"""Making the simulator a run uses: the named adapter, with the tactile model on its pads,
under a realism profile. The one place where the contract, the adapters (by name) and the
tactile model meet."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from harness.kernel.catalog import SIMS
from harness.kernel.realism import RealismProfile
from harness.kernel.sim import SimAdapter
from harness.tactile.sensor import TactileSensor
from harness.tactile.settings import TactileConfig


def make_sim(sim: str, control_hz: float = 20.0, engine: dict[str, Any] | None = None,
             realism: dict[str, Any] | RealismProfile | None = None,
             tactile: TactileConfig | None = None) -> SimAdapter:
    """An adapter of simulator `sim` with both pads' tactile sensor attached. `realism`
    (a profile or its dict; None: the ideal robot) sets the control and sensing rates, the
    latency and the sensor noise."""
    profile = realism if isinstance(realism, RealismProfile) else \
        RealismProfile.from_dict(realism)
    config = profile.adapter_config(control_hz, engine or {})
    sensor_cfg = replace(tactile or TactileConfig(), **profile.sensor_noise())
    return SIMS.get(sim)(config, TactileSensor(sensor_cfg))
