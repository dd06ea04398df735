"""Episode videos: an evaluated episode played again with its frames recorded.

Episodes are deterministic by seed, so a video is made after the evaluation by running the
chosen episode once more with a watcher on its observations (the evaluation itself renders
nothing). Each frame is the head camera | the wrist camera | the left and right pads'
tactile images, one per decision, with a caption; encoded as H.264 MP4 in the worker
(imageio-ffmpeg ships its own ffmpeg). The replay's record comes back with it, so the
caller can check that it is the episode that was evaluated. A tactile strip (a few
decisions' pad images with the marker motion drawn) comes with each video.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import cv2
import numpy as np

from harness.kernel.types import PADS, EpisodeRecord, Observation
from harness.runtime.execution.jobs import EpisodeJob, WorkerContext
from harness.tactile.strip import render_strip

CAPTION = 16  # px above the panels
STRIP_FRAMES = 6


def choose(records: list[EpisodeRecord], per_outcome: int) -> list[EpisodeRecord]:
    """The first `per_outcome` successes and failures of one task's episodes, by index."""
    ordered = sorted(records, key=lambda r: r.index)
    wins = [r for r in ordered if r.success][:per_outcome]
    losses = [r for r in ordered if not r.success and r.error is None][:per_outcome]
    return sorted(wins + losses, key=lambda r: r.index)


def compose_frame(obs: Observation, caption: str, width: int, height: int) -> np.ndarray:
    """(H, W, 3) uint8: head | wrist | left pad | right pad, under a caption; W and H are
    multiples of 16 (what H.264 encoders want)."""
    panels = [obs.camera("head", width, height), obs.camera("wrist", width, height)]
    if obs.tactile is not None:
        for pad in PADS:
            rgb = obs.tactile[pad].rgb
            w = max(1, round(rgb.shape[1] * height / rgb.shape[0]))
            panels.append(cv2.resize(rgb, (w, height), interpolation=cv2.INTER_NEAREST))
    row = np.concatenate([np.asarray(p, np.uint8)[..., :3] for p in panels], axis=1)
    top = np.full((CAPTION, row.shape[1], 3), 255, np.uint8)
    cv2.putText(top, caption, (3, CAPTION - 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1,
                cv2.LINE_AA)
    frame = np.concatenate([top, row], axis=0)
    h, w = frame.shape[:2]
    pad_h, pad_w = (-h) % 16, (-w) % 16
    return np.pad(frame, ((0, pad_h), (0, pad_w), (0, 0)), constant_values=255)


def encode_mp4(frames: list[np.ndarray], fps: float) -> bytes:
    import imageio.v2 as imageio

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "episode.mp4"
        with imageio.get_writer(path, fps=fps, codec="libx264", quality=6,
                                macro_block_size=16, ffmpeg_log_level="error") as writer:
            for f in frames:
                writer.append_data(f)
        return path.read_bytes()


def encode_png(rgb: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    if not ok:
        raise OSError("could not encode the tactile strip")
    return buf.tobytes()


@dataclass(frozen=True)
class VideoJob(EpisodeJob):
    """An evaluated episode again, recorded: {record, mp4 bytes, strip png bytes}."""

    label: ClassVar[str] = "episode videos"

    width: int = 160
    height: int = 128
    fps: float = 10.0

    def run(self, ctx: WorkerContext) -> dict[str, Any]:
        frames: list[np.ndarray] = []
        readings: list[tuple[str, Any]] = []

        def watch(obs: Observation) -> None:
            frames.append(compose_frame(obs, f"{self.task} #{self.index} step {obs.step}",
                                        self.width, self.height))
            if obs.tactile is not None:
                readings.append((f"step {obs.step}", obs.tactile))

        rec = self.episode(ctx, watch)
        picks = np.linspace(0, len(readings) - 1, min(STRIP_FRAMES, len(readings))).round()
        strip = render_strip([readings[int(i)] for i in picks]) if readings else None
        return {"record": rec, "mp4": encode_mp4(frames, self.fps) if frames else b"",
                "strip": encode_png(strip) if strip is not None else b""}
