"""The tactile sensors of both pads: state integrated every control step, readings computed
only when something reads them.

The adapter calls `integrate` after every control step with each pad's contact patches
(that advances the stick-slip springs, the only state the model has) and keeps the sensor
state in its snapshots. `reading()` returns a frozen view of the current and previous
step; its depth maps, images, markers and descriptors are computed on first access.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property, lru_cache

import numpy as np

from harness.kernel.scene import Scene
from harness.kernel.types import PADS, ContactPatch
from harness.tactile import descriptors as desc
from harness.tactile.depth import (
    Surface,
    footprint_box_mm,
    gel_depth,
    patch_depths,
    surfaces_of,
)
from harness.tactile.markers import marker_array, marker_motion_mm
from harness.tactile.settings import Grid, TactileConfig, marker_reference_mm
from harness.tactile.shading import shade
from harness.tactile.shear import Spring, step_springs


@dataclass(frozen=True)
class Frame:
    """What the sensors know after one control step (immutable, so snapshots share it)."""

    step: int
    patches: dict[str, list[ContactPatch]] = field(
        default_factory=lambda: {pad: [] for pad in PADS})
    springs: dict[str, dict[str, Spring]] = field(
        default_factory=lambda: {pad: {} for pad in PADS})
    noise_stream: tuple[int, ...] = ()  # extra key of this frame's image and marker noise


@lru_cache(maxsize=8)
def _grids(cfg: TactileConfig) -> tuple[Grid, Grid]:
    return Grid.over_gel(cfg, cfg.coarse_mm_per_px), Grid.over_gel(cfg, cfg.mm_per_px)


@lru_cache(maxsize=8)
def reference_image(cfg: TactileConfig) -> np.ndarray:
    """The no-contact image every pad shows when nothing touches it."""
    _, fine = _grids(cfg)
    img = shade(cfg, np.zeros(fine.shape), marker_reference_mm(cfg))
    img.setflags(write=False)
    return img


class PadReading:
    """One pad at one step. Everything is computed on first access and then kept."""

    def __init__(self, cfg: TactileConfig, surfaces: dict[str, Surface], frame: Frame,
                 pad: str) -> None:
        self.cfg, self.surfaces, self.pad = cfg, surfaces, pad
        self.step, self.noise_stream = frame.step, frame.noise_stream
        self.patches = frame.patches[pad]
        self.springs = frame.springs[pad]

    @cached_property
    def _coarse(self) -> tuple[np.ndarray, list[np.ndarray]]:
        coarse, _ = _grids(self.cfg)
        per_patch = patch_depths(self.patches, self.surfaces, coarse)
        return gel_depth(per_patch, coarse, self.cfg), per_patch

    @cached_property
    def marker_motion_mm(self) -> np.ndarray:
        """(63, 2) marker displacement from rest, mm, in this pad's frame (with tracking
        noise when the config asks for it, in contact or not, as a real tracker has)."""
        coarse, _ = _grids(self.cfg)
        depth, per_patch = self._coarse
        motion = marker_motion_mm(depth, per_patch, self.patches, self.springs, coarse,
                                  self.cfg)
        if self.cfg.marker_noise_px > 0:  # seeded by step and pad: reproducible
            rng = np.random.default_rng([self.step, PADS.index(self.pad), 1, *self.noise_stream])
            motion = motion + rng.normal(0.0, self.cfg.marker_noise_px * self.cfg.mm_per_px,
                                         motion.shape)
        return motion

    @property
    def markers_moved(self) -> bool:
        """Whether any marker moved more than active_marker_mm: m's `active` > 0 for this
        pad, without the rest of the descriptor (the same markers, the same test)."""
        mag = np.linalg.norm(self.marker_motion_mm, axis=1)
        return bool(np.any(mag > self.cfg.active_marker_mm))

    @property
    def markers(self) -> np.ndarray:
        """(2, 63, 2): [reference, current] x 63 markers x (u, v) pixels."""
        return marker_array(self.cfg, self.marker_motion_mm)

    @cached_property
    def press_depth(self) -> np.ndarray:
        """(height, width) gel indentation in mm at the image resolution."""
        coarse, fine = _grids(self.cfg)
        # Rays only where the coarse grid found a footprint (plus a coarse cell and the blur).
        margin = coarse.spacing_mm + 3.0 * self.cfg.blur_sigma_mm
        boxes = [footprint_box_mm(d, coarse, p, margin)
                 for d, p in zip(self._coarse[1], self.patches)]
        return gel_depth(patch_depths(self.patches, self.surfaces, fine, boxes), fine, self.cfg)

    @cached_property
    def rgb(self) -> np.ndarray:
        """(height, width, 3) uint8 tactile image; the reference image at no contact
        (plus the image noise, when the config has any: a camera is noisy in contact or
        not)."""
        if not self.patches and self.cfg.noise_std <= 0:
            return reference_image(self.cfg)
        markers = marker_reference_mm(self.cfg) + self.marker_motion_mm
        noise = None
        if self.cfg.noise_std > 0:  # seeded by step and pad: readings stay reproducible
            noise = np.random.default_rng([self.step, PADS.index(self.pad), *self.noise_stream])
        return shade(self.cfg, self.press_depth, markers, noise)

    @property
    def slip_utilisation(self) -> float:
        """Largest |shift| / (mu F_n / k_t) over the touching bodies (1 = slipping)."""
        return max((s.utilisation for s in self.springs.values()), default=0.0)


class TactileReading:
    """Both pads at one decision point, plus the descriptors m and z."""

    def __init__(self, cfg: TactileConfig, now: dict[str, PadReading],
                 prev: dict[str, PadReading]) -> None:
        self.cfg = cfg
        self.step = now["left"].step
        self._pads, self._prev = now, prev

    def __getitem__(self, pad: str) -> PadReading:
        if pad not in self._pads:
            raise KeyError(f"unknown pad {pad!r}; valid: {list(PADS)}")
        return self._pads[pad]

    @property
    def reference_rgb(self) -> np.ndarray:
        return reference_image(self.cfg)

    @cached_property
    def m(self) -> np.ndarray:
        """(21,) marker-derived contact descriptor (names: descriptors.M_NAMES)."""
        left = desc.pad_marker_descriptor(self["left"].marker_motion_mm, self.cfg)
        right = desc.pad_marker_descriptor(
            desc.mirror_markers(self["right"].marker_motion_mm, self.cfg), self.cfg)
        return desc.bilateral(left, right)

    @cached_property
    def z(self) -> np.ndarray:
        """(45,) bilateral tactile-image summary (names: descriptors.Z_NAMES)."""
        ref = self.reference_rgb.astype(np.float32)
        parts = []
        for pad in PADS:
            img, prev, ref_p = self[pad].rgb, self._prev[pad].rgb, ref
            if pad == "right":  # image rows run along the pad's y: flip to mirror
                img, prev, ref_p = img[::-1], prev[::-1], ref[::-1]
            parts.append(desc.pad_image_summary(img, ref_p, prev))
        return desc.bilateral(*parts)


class TactileSensor:
    """The two pads' gels of one adapter: the springs' state and the scene's surfaces.

    The readings of the current and the previous step are kept, so a policy that reads the
    images every step renders each frame once (z needs the previous frame too)."""

    def __init__(self, cfg: TactileConfig | None = None) -> None:
        self.cfg = cfg or TactileConfig()
        self.surfaces: dict[str, Surface] = {}
        self.noise_stream: tuple[int, ...] = ()  # set by the adapter (SimAdapter.noise)
        self._set(Frame(0), Frame(0))

    def _set(self, now: Frame, prev: Frame) -> None:
        self.now, self.prev = now, prev
        self._now = {pad: PadReading(self.cfg, self.surfaces, now, pad) for pad in PADS}
        self._prev = {pad: PadReading(self.cfg, self.surfaces, prev, pad) for pad in PADS}

    def reset(self, scene: Scene, step: int = 0) -> None:
        self.surfaces = surfaces_of(scene)
        self._set(Frame(step), Frame(step))

    def integrate(self, step: int, patches: dict[str, list[ContactPatch]]) -> None:
        friction = {name: s.friction for name, s in self.surfaces.items()}
        springs = {pad: step_springs(self.now.springs[pad], patches[pad], friction, self.cfg)
                   for pad in PADS}
        self.prev, self.now = self.now, Frame(step, patches, springs, self.noise_stream)
        self._prev = self._now
        self._now = {pad: PadReading(self.cfg, self.surfaces, self.now, pad) for pad in PADS}

    def get_state(self) -> tuple[Frame, Frame]:
        return self.now, self.prev

    def set_state(self, state: tuple[Frame, Frame]) -> None:
        self._set(*state)

    def reading(self) -> TactileReading:
        return TactileReading(self.cfg, self._now, self._prev)
