"""How busy the machine was while a run ran: the 1-minute load average, sampled by a daemon
thread, beside the number of cores. A run's own work keeps the load at about its workers;
a mean load well above the cores means something else shared the machine, and the run's
wall times are then not its own (its episodes are: they do not depend on the load)."""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from typing import Any

EVERY_S = 15.0
SHARED_ABOVE = 1.25  # x the cores: a mean load above this is a shared machine


def _load() -> float:
    return os.getloadavg()[0]


class LoadSampler:
    """Samples the load every `every_s` seconds from start() to stop(); `earlier` carries a
    resumed run's earlier sessions (the dict `figures()` returned; a session killed before
    its end leaves none)."""

    def __init__(self, every_s: float = EVERY_S, read: Callable[[], float] = _load,
                 earlier: dict[str, Any] | None = None) -> None:
        self.every_s, self.read = every_s, read
        earlier = earlier or {}
        self.total = float(earlier.get("mean", 0.0)) * int(earlier.get("samples", 0))
        self.samples = int(earlier.get("samples", 0))
        self.peak = float(earlier.get("max", 0.0))
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def sample(self) -> None:
        value = self.read()
        self.total += value
        self.samples += 1
        self.peak = max(self.peak, value)

    def _loop(self) -> None:
        while not self._stop.wait(self.every_s):
            self.sample()

    def start(self) -> "LoadSampler":
        self.sample()
        self._thread = threading.Thread(target=self._loop, daemon=True, name="load-sampler")
        self._thread.start()
        return self

    def stop(self) -> dict[str, Any]:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=self.every_s + 1)
        self.sample()
        return self.figures()

    def figures(self) -> dict[str, Any]:
        mean = self.total / self.samples if self.samples else 0.0
        cores = os.cpu_count() or 1
        return {"mean": mean, "max": self.peak, "samples": self.samples, "cores": cores,
                "shared": shared(mean, cores)}


def shared(mean_load: float, cores: int) -> bool:
    """Whether a run with this mean load shared the machine with other work."""
    return mean_load > SHARED_ABOVE * cores
