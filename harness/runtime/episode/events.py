"""Contact events: the moments where touch may matter, read from the marker descriptor m.

ViTaR decides at contact events, not at every step: when touch is established at the
hand-over (`grasp`), when a pad gains or loses contact (`touch_onset`, `touch_loss`), when
the mean marker displacement moves (`shear`: the held object meets a rim or a surface,
starts to slip, or loads the pads when it is lifted), and when the normal load changes
(`load`: a stall against a surface, a set-down, a tighter grip). Each change is measured
against m at the last event, so slow build-up (a creeping slip) fires too, once it is large
enough.

Every event moves the detector's reference point; a task's `decision_events` say which
kinds are decision points for it. One detector serves branch collection (decision points
of the base's training rollouts) and deployment (when the method decides), so both see the
same points. It reads only what a method observes (m), never the engine.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from harness.kernel.types import PADS
from harness.tactile.descriptors import M_NAMES

EVENT_KINDS = ("grasp", "touch_onset", "touch_loss", "shear", "load")


def _columns(quantity: str) -> list[int]:
    return [M_NAMES.index(f"{pad}/{quantity}") for pad in PADS]


ACTIVE, DX, DY, LOAD = (_columns(q) for q in ("active", "mean_dx", "mean_dy", "divergence"))


@dataclass(frozen=True)
class EventConfig:
    """Thresholds on the change of one pad's m since the last event."""

    active: float = 0.15  # fraction of active markers
    shear_mm: float = 0.3  # mean marker displacement (mm)
    load: float = 0.02  # divergence of the marker field (normal load)
    refractory: int = 4  # steps after an event before the next may fire


def _read(m: np.ndarray | Callable[[], np.ndarray]) -> np.ndarray:
    return np.asarray(m() if callable(m) else m, dtype=float)


class ContactEvents:
    """Feed it m at every decision; it says which event (if any) that observation is, if
    it is one of the kinds it decides at (`decides_at`, e.g. a task's decision_events).
    Every event moves the reference point, whether it decides at its kind or not."""

    def __init__(self, cfg: EventConfig | None = None,
                 decides_at: tuple[str, ...] = EVENT_KINDS) -> None:
        bad = sorted(set(decides_at) - set(EVENT_KINDS))
        if bad:
            raise ValueError(f"unknown contact event kind(s) {bad}; valid: "
                             f"{', '.join(EVENT_KINDS)}")
        self.cfg = cfg or EventConfig()
        self.decides_at = tuple(decides_at)
        self._ref: np.ndarray | None = None
        self._quiet = 0

    def update(self, m: np.ndarray | Callable[[], np.ndarray]) -> str | None:
        """m, or a function that reads it: then it is read only when the detector needs it
        (not in the refractory steps after an event, where m costs ~1 ms for nothing)."""
        if self._ref is None:  # the hand-over: the pre-phase has closed the gripper
            return self._fire(_read(m), "grasp")
        if self._quiet > 0:
            self._quiet -= 1
            return None
        now = _read(m)
        kind = self._kind(now - self._ref)
        return self._fire(now, kind) if kind else None

    def _fire(self, m: np.ndarray, kind: str) -> str | None:
        self._ref, self._quiet = m, self.cfg.refractory - 1
        return kind if kind in self.decides_at else None

    def _kind(self, d: np.ndarray) -> str | None:
        c = self.cfg
        active = d[ACTIVE]
        if np.max(np.abs(active)) >= c.active:
            return "touch_onset" if active[np.argmax(np.abs(active))] > 0 else "touch_loss"
        if np.max(np.hypot(d[DX], d[DY])) >= c.shear_mm:
            return "shear"
        if np.max(np.abs(d[LOAD])) >= c.load:
            return "load"
        return None
