"""Demonstrations (harness/runtime/records/demos.py) and the object estimate they record: the
expert's own episodes, in robomimic's layout, cached, and nothing a camera could not see."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from harness.bases.scripted import ScriptedReference
from harness.kernel.catalog import METHODS
from harness.runtime.episode.method_api import TrainContext
from harness.runtime.episode.protocol import train_seed
from harness.runtime.episode.rollout import run_episode
from harness.runtime.episode.simulator import make_sim
from harness.runtime.execution import executors
from harness.runtime.execution.worker import WorkerSpec
from harness.runtime.records.demos import collect_demos, load_demos
from harness.tasks import TASKS

TASK = "lift_can"


def context(tmp_path, jobs_seen: list) -> TrainContext:
    spec = WorkerSpec(sim="pybullet", method=None)

    def run(jobs):
        jobs = list(jobs)
        jobs_seen.extend(jobs)
        return executors.run("serial", spec, jobs)

    return TrainContext(sim="pybullet", engine={}, control_hz=20.0, rollout={}, tasks=(TASK,),
                        seed=0, work_dir=tmp_path / "w", cache_dir=tmp_path / "c", run=run)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("demos")
    jobs: list = []
    ctx = context(tmp, jobs)
    logged = []
    ctx.log_dataset = lambda p, name, digest: logged.append((p, name, digest))
    path = collect_demos(ctx, TASK, 2)
    return ctx, path, jobs, logged


def test_demonstrations_are_the_experts_own_successful_episodes(recorded):
    _, path, _, _ = recorded
    demos, meta = load_demos(path)
    assert len(demos) == 2 and meta["env_args"]["task"] == TASK
    sim = make_sim("pybullet")
    try:
        for d in demos:  # method=expert on the same seed: the same episode
            rec = run_episode(sim, TASKS.get(TASK)(), METHODS.get("expert")(),
                              ScriptedReference(), d["seed"])
            assert rec.success and rec.steps == len(d["actions"])
    finally:
        sim.close()
    assert [d["seed"] for d in demos] == meta["seeds_tried"][:2]
    assert all(s == train_seed(0, 5000 + i) for i, s in enumerate(meta["seeds_tried"]))


def test_the_file_has_robomimics_layout(recorded):
    _, path, _, _ = recorded
    with h5py.File(path, "r") as f:
        assert list(f["mask/train"][()]) == [b"demo_0", b"demo_1"]
        demo = f["data/demo_0"]
        n = demo.attrs["num_samples"]
        assert demo["actions"].shape == (n, 7) and demo["dones"][-1] == 1
        obs = demo["obs"]
        assert obs["robot0_eef_pos"].shape == (n, 3) and obs["robot0_eef_quat"].shape == (n, 4)
        assert obs["tactile_m"].shape == (n, 21) and obs["tactile_z"].shape == (n, 45)
        assert obs["agentview_image"].shape == (n, 64, 64, 3)
        assert obs["agentview_image"].dtype == np.uint8
        assert f["data"].attrs["total"] == sum(f[f"data/{k}"].attrs["num_samples"]
                                               for k in ("demo_0", "demo_1"))


def test_demonstrations_are_reused_not_recorded_again(recorded, tmp_path):
    ctx, path, jobs, logged = recorded
    before = len(jobs)
    assert collect_demos(ctx, TASK, 2) == path and len(jobs) == before
    assert [entry[1] for entry in logged] == [f"demos_{TASK}"] * 2  # an input of each run
    assert collect_demos(ctx, TASK, 1) != path  # another count, another file
    with pytest.raises(ValueError, match="count must be >= 1, got 0"):
        collect_demos(ctx, TASK, 0)


def test_robomimics_own_loader_reads_the_file_with_its_defaults(recorded):
    """robomimic's SequenceDataset as its training scripts build it (next_obs loaded), and
    the env metadata its FileUtils.get_env_metadata_from_dataset reads (that module itself
    needs torchvision, not installed here; it reads data.attrs["env_args"] as JSON)."""
    from robomimic.utils.dataset import SequenceDataset

    _, path, _, _ = recorded
    keys = ("robot0_eef_pos", "object", "tactile_m")
    data = SequenceDataset(str(path), obs_keys=keys, dataset_keys=("actions", "rewards",
                                                                   "dones"), seq_length=3)
    demos, _ = load_demos(path)
    first = demos[0]
    item = data[0]
    for key in keys:
        np.testing.assert_allclose(item["obs"][key], first["obs"][key][:3])
        np.testing.assert_allclose(item["next_obs"][key], first["obs"][key][1:4])
    np.testing.assert_allclose(item["actions"], first["actions"][:3])
    last = first["next_obs"]["robot0_eef_pos"][-1]  # after the last action: the end state
    assert not np.array_equal(last, first["obs"]["robot0_eef_pos"][-1])
    with h5py.File(path, "r") as f:
        meta = json.loads(f["data"].attrs["env_args"])
    assert meta["env_name"] == TASK and meta["type"] == 2
    assert meta["env_kwargs"]["sim"] == "pybullet"
    assert len(data) == sum(len(d["actions"]) for d in demos)


def test_the_lerobot_export_has_the_layout_lerobots_loader_reads(recorded, tmp_path):
    """LeRobotDataset v3.0 as LeRobot 0.4's loader reads a local root (LeRobot itself does
    not install here: its torchvision pin): every file it opens, the five index features,
    one data column per non-video feature, contiguous indices, episode spans, the task as
    the tasks table's index, and videos whose frame k of an episode sits at
    from_timestamp + k / fps."""
    import imageio.v3 as iio
    import pandas as pd
    import pyarrow.parquet as pq

    from harness.runtime.records.lerobot import export_lerobot
    from tests.harness_cli import harness

    _, path, _, _ = recorded
    demos, _ = load_demos(path)
    root = tmp_path / "lerobot"
    res = harness("export-demos", f"demos={path}", f"out={root}", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    info = json.loads((root / "meta/info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == 20
    n = sum(len(d["actions"]) for d in demos)
    assert info["total_frames"] == n and info["total_episodes"] == 2
    features = info["features"]
    for name in ("timestamp", "frame_index", "episode_index", "index", "task_index"):
        assert features[name]["shape"] == [1]
    videos = [k for k, f in features.items() if f["dtype"] == "video"]
    assert sorted(videos) == ["observation.images.head", "observation.images.wrist"]

    table = pq.read_table(root / "data/chunk-000/file-000.parquet")
    assert set(table.column_names) == set(features) - set(videos)
    state = np.array(table.column("observation.state").to_pylist())
    assert state.shape == (n, features["observation.state"]["shape"][0])
    np.testing.assert_allclose(state[:len(demos[0]["actions"]), :3],
                               demos[0]["obs"]["robot0_eef_pos"], rtol=1e-6)
    scene = np.array(table.column("observation.environment_state").to_pylist())
    np.testing.assert_allclose(scene[0], demos[0]["obs"]["object"][0], rtol=1e-6)
    assert table.column("index").to_pylist() == list(range(n))
    frames = np.array(table.column("frame_index").to_pylist())
    np.testing.assert_allclose(table.column("timestamp").to_pylist(), frames / 20, atol=1e-6)

    episodes = pq.read_table(root / "meta/episodes/chunk-000/file-000.parquet").to_pandas()
    assert episodes["episode_index"].tolist() == [0, 1]
    assert episodes["dataset_to_index"].tolist() == np.cumsum(episodes["length"]).tolist()
    tasks = pd.read_parquet(root / "meta/tasks.parquet")
    assert tasks.iloc[0].name == TASKS.get(TASK).instruction == episodes["tasks"][1][0]
    stats = json.loads((root / "meta/stats.json").read_text())
    assert stats["observation.images.head"]["mean"][0] == [[stats["observation.images.head"]
                                                             ["mean"][0][0][0]]]
    assert stats["action"]["count"] == [n]

    video = iio.imread(root / "videos/observation.images.head/chunk-000/file-000.mp4",
                       index=None)
    assert len(video) == n  # every frame of both episodes, in order
    second = int(episodes["dataset_from_index"][1])
    assert episodes["videos/observation.images.head/from_timestamp"][1] == second / 20
    recorded_frame = demos[1]["obs"]["agentview_image"][0].astype(float)
    assert np.abs(video[second].astype(float) - recorded_frame).mean() < 8  # H.264, lossy
    with pytest.raises(ValueError, match="no demonstrations"):
        export_lerobot(_empty_demos(tmp_path), tmp_path / "none")


def _empty_demos(tmp_path):
    from harness.runtime.records.demos import save_demos

    return save_demos(tmp_path / "empty.hdf5", [], {"task": TASK, "hz": 20.0}, {}, [])
