"""The demonstrations in LeRobotDataset v3.0's layout, which LeRobot (0.4.x) reads from a
local folder (`LeRobotDataset(repo_id, root=...)`) and trains from:

    meta/info.json                          codebase_version "v3.0", fps, features, totals
    meta/stats.json                         per feature: min max mean std count q01..q99
    meta/tasks.parquet                      index: the task's instruction; column task_index
    meta/episodes/chunk-000/file-000.parquet  one row per episode: its rows and video spans
    data/chunk-000/file-000.parquet         one row per step, every non-video feature
    videos/<camera key>/chunk-000/file-000.mp4  each camera's frames, episodes one after another

Features, from the robomimic-layout HDF5 file (harness/runtime/records/demos.py):
`observation.state` (grasp frame position, quaternion x y z w, gripper opening and command),
`observation.environment_state` (the task's scene estimate, `Observation.objects()`),
`observation.tactile.m` and `.z` (both pads' descriptors), `action` (delta_ee and absolute
gripper), the cameras as videos (`observation.images.head`, `.wrist`, H.264 at the control
rate, frame k of an episode at k / fps), and LeRobot's five index features. One file per
kind holds every episode (a task's 50 demonstrations are well under LeRobot's 100 MB data
and 200 MB video file limits). LeRobot itself does not install beside this project's torch
(its torchvision pin), so tests/test_demos.py checks the folder against what its loader
reads and requires, written from LeRobot's format, and decodes the videos.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from harness.runtime.records.demos import IMAGE_KEYS, load_demos
from harness.tasks import TASKS

CODEBASE_VERSION = "v3.0"
CHUNKS_SIZE = 1000  # files per chunk folder (LeRobot's default)
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)
CAMERAS = {key: f"observation.images.{camera}" for camera, key in IMAGE_KEYS.items()}
# (feature, the HDF5 observation keys it concatenates, names)
VECTORS = (
    ("observation.state", ("robot0_eef_pos", "robot0_eef_quat", "robot0_gripper_qpos"),
     ["x", "y", "z", "qx", "qy", "qz", "qw", "gripper_opening", "gripper_command"]),
    ("observation.environment_state", ("object",), None),
    ("observation.tactile.m", ("tactile_m",), None),
    ("observation.tactile.z", ("tactile_z",), None),
)
ACTION_NAMES = ["dx", "dy", "dz", "droll", "dpitch", "dyaw", "gripper"]
INDEX_FEATURES = {"timestamp": "float32", "frame_index": "int64", "episode_index": "int64",
                  "index": "int64", "task_index": "int64"}


def _vector_feature(values: np.ndarray, names: list[str] | None) -> dict[str, Any]:
    return {"dtype": "float32", "shape": [int(values.shape[1])], "names": names}


def _stats(values: np.ndarray) -> dict[str, list]:
    """LeRobot's per-feature statistics over rows (axis 0)."""
    v = np.asarray(values, dtype=np.float64)
    out = {"min": v.min(axis=0), "max": v.max(axis=0), "mean": v.mean(axis=0),
           "std": v.std(axis=0), "count": np.array([len(v)])}
    for q in QUANTILES:
        out[f"q{int(round(q * 100)):02d}"] = np.quantile(v, q, axis=0)
    return {k: np.atleast_1d(x).tolist() for k, x in out.items()}


def _image_stats(frames: np.ndarray) -> dict[str, list]:
    """Per channel over every pixel of every frame, in [0, 1], each shaped (3, 1, 1) as
    LeRobot keeps camera statistics; count is the number of frames."""
    pixels = frames.reshape(-1, frames.shape[-1]).astype(np.float64) / 255.0
    out = {k: [[[c]] for c in v] for k, v in _stats(pixels).items() if k != "count"}
    out["count"] = [len(frames)]
    return out


def _write_video(path: Path, frames: np.ndarray, fps: float) -> None:
    import imageio.v2 as imageio

    path.parent.mkdir(parents=True, exist_ok=True)
    # every other frame a keyframe, as LeRobot encodes, so a seek decodes little
    with imageio.get_writer(path, fps=fps, codec="libx264", pixelformat="yuv420p",
                            macro_block_size=16, ffmpeg_log_level="error",
                            output_params=["-g", "2"]) as writer:
        for frame in frames:
            writer.append_data(frame)


def export_lerobot(demos_path: Path, root: Path) -> Path:
    """Write `demos_path`'s demonstrations to `root` (replaced if it exists) in LeRobot's
    v3.0 layout; returns root."""
    import pandas as pd
    import pyarrow as pa
    import pyarrow.parquet as pq

    demos, meta = load_demos(Path(demos_path))
    if not demos:
        raise ValueError(f"{demos_path}: no demonstrations to export")
    identity = meta["env_args"]
    fps = float(identity["hz"])
    instruction = TASKS.get(identity["task"]).instruction
    root = Path(root)
    if root.exists():
        shutil.rmtree(root)
    lengths = [len(d["actions"]) for d in demos]
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(int)
    total = int(sum(lengths))

    columns: dict[str, np.ndarray] = {}
    features: dict[str, dict[str, Any]] = {}
    for name, keys, names in VECTORS:
        if not all(k in demos[0]["obs"] for k in keys):
            continue  # (z is recorded only if asked for)
        columns[name] = np.concatenate([np.concatenate([d["obs"][k] for k in keys], axis=1)
                                        for d in demos]).astype(np.float32)
        features[name] = _vector_feature(columns[name], names)
    columns["action"] = np.concatenate([d["actions"] for d in demos]).astype(np.float32)
    features["action"] = _vector_feature(columns["action"], ACTION_NAMES)
    frame = np.concatenate([np.arange(n) for n in lengths])
    columns.update({
        "timestamp": (frame / fps).astype(np.float32), "frame_index": frame.astype(np.int64),
        "episode_index": np.repeat(np.arange(len(demos)), lengths).astype(np.int64),
        "index": np.arange(total, dtype=np.int64), "task_index": np.zeros(total, np.int64)})
    for name, dtype in INDEX_FEATURES.items():
        features[name] = {"dtype": dtype, "shape": [1], "names": None}

    arrays, fields = [], []
    for name, values in columns.items():
        if values.ndim == 2:  # a vector per row: a fixed-size list, as LeRobot writes it
            arrays.append(pa.FixedSizeListArray.from_arrays(pa.array(values.reshape(-1)),
                                                            values.shape[1]))
        else:
            arrays.append(pa.array(values))
        fields.append(pa.field(name, arrays[-1].type))
    data_file = root / DATA_PATH.format(chunk_index=0, file_index=0)
    data_file.parent.mkdir(parents=True)
    pq.write_table(pa.Table.from_arrays(arrays, schema=pa.schema(fields)), data_file)

    stats = {name: _stats(v.reshape(len(v), -1)) for name, v in columns.items()}
    episodes: dict[str, list] = {
        "episode_index": list(range(len(demos))), "tasks": [[instruction]] * len(demos),
        "length": lengths, "data/chunk_index": [0] * len(demos),
        "data/file_index": [0] * len(demos), "dataset_from_index": starts.tolist(),
        "dataset_to_index": (starts + np.array(lengths)).tolist()}
    for key, feature in CAMERAS.items():
        if key not in demos[0]["obs"]:
            continue
        frames = np.concatenate([d["obs"][key] for d in demos])
        _write_video(root / VIDEO_PATH.format(video_key=feature, chunk_index=0,
                                              file_index=0), frames, fps)
        h, w, c = frames.shape[1:]
        features[feature] = {
            "dtype": "video", "shape": [int(h), int(w), int(c)],
            "names": ["height", "width", "channels"],
            "info": {"video.height": int(h), "video.width": int(w), "video.codec": "h264",
                     "video.pix_fmt": "yuv420p", "video.is_depth_map": False,
                     "video.fps": int(round(fps)), "video.channels": int(c),
                     "has_audio": False}}
        stats[feature] = _image_stats(frames)
        episodes[f"videos/{feature}/chunk_index"] = [0] * len(demos)
        episodes[f"videos/{feature}/file_index"] = [0] * len(demos)
        episodes[f"videos/{feature}/from_timestamp"] = (starts / fps).tolist()
        episodes[f"videos/{feature}/to_timestamp"] = ((starts + np.array(lengths)) / fps).tolist()
    episodes["meta/episodes/chunk_index"] = [0] * len(demos)
    episodes["meta/episodes/file_index"] = [0] * len(demos)
    episodes_file = root / "meta/episodes/chunk-000/file-000.parquet"
    episodes_file.parent.mkdir(parents=True)
    pq.write_table(pa.table(episodes), episodes_file)
    pd.DataFrame({"task_index": [0]}, index=[instruction]).to_parquet(root / "meta/tasks.parquet")

    info = {"codebase_version": CODEBASE_VERSION, "robot_type": "panda",
            "total_episodes": len(demos), "total_frames": total, "total_tasks": 1,
            "chunks_size": CHUNKS_SIZE, "data_files_size_in_mb": 100,
            "video_files_size_in_mb": 200, "fps": int(round(fps)),
            "splits": {"train": f"0:{len(demos)}"}, "data_path": DATA_PATH,
            "video_path": VIDEO_PATH if any(k in demos[0]["obs"] for k in CAMERAS) else None,
            "features": features,
            "harness": {"env_kwargs": identity, "seeds": [d["seed"] for d in demos]}}
    (root / "meta/info.json").write_text(json.dumps(info, indent=2))
    (root / "meta/stats.json").write_text(json.dumps(stats, indent=2))
    return root
