"""A picture strip of tactile frames for a person to look at: per frame, both pads' tactile
RGB (left above right) with the marker motion drawn as arrows, and the phase's name."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from harness.kernel.types import PADS
from harness.tactile.sensor import TactileReading

SCALE = 2  # image upscaling, for legible arrows
ARROW_GAIN = 3.0  # arrows show 3x the marker motion (a 1 px shift would be invisible)
ARROW_COLOUR = (255, 255, 255)
LABEL_HEIGHT = 18


def pad_panel(reading: TactileReading, pad: str) -> np.ndarray:
    img = cv2.resize(reading[pad].rgb, None, fx=SCALE, fy=SCALE,
                     interpolation=cv2.INTER_NEAREST)
    ref, cur = reading[pad].markers
    for (u0, v0), (u1, v1) in zip(ref, cur):
        tip = (u0 + ARROW_GAIN * (u1 - u0), v0 + ARROW_GAIN * (v1 - v0))
        start = (int(round(SCALE * u0)), int(round(SCALE * v0)))
        end = (int(round(SCALE * tip[0])), int(round(SCALE * tip[1])))
        if start != end:
            cv2.arrowedLine(img, start, end, ARROW_COLOUR, 1, cv2.LINE_AA, tipLength=0.3)
    return img


def render_strip(frames: list[tuple[str, TactileReading]]) -> np.ndarray:
    """(H, W, 3) uint8 RGB: one column per (label, reading)."""
    columns = []
    for label, reading in frames:
        panels = [pad_panel(reading, pad) for pad in PADS]
        head = np.full((LABEL_HEIGHT, panels[0].shape[1], 3), 255, np.uint8)
        cv2.putText(head, label, (4, LABEL_HEIGHT - 5), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                    (0, 0, 0), 1, cv2.LINE_AA)
        gap = np.full((2, panels[0].shape[1], 3), 255, np.uint8)
        columns.append(np.concatenate([head, panels[0], gap, panels[1]], axis=0))
        columns.append(np.full((columns[-1].shape[0], 4, 3), 255, np.uint8))
    return np.concatenate(columns[:-1], axis=1)


def save_png(rgb: np.ndarray, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR),
                       [cv2.IMWRITE_PNG_COMPRESSION, 9]):
        raise OSError(f"could not write {path}")
    return path
