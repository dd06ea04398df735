"""PyBullet's reset keeps the loaded robot and rebuilds only the scene (sim.engine.keep_robot,
the default): an episode must be exactly the one a freshly reloaded engine gives, whatever
ran before it on the same adapter."""

import numpy as np
import pytest

from adapters.pybullet import adapter as pybullet_adapter
from harness.bases.scripted import ScriptedReference
from harness.runtime.episode.rollout import run_episode
from harness.runtime.episode.simulator import make_sim
from harness.tasks import TASKS
from methods.reference import FrozenReference


def _episode(sim, task_name: str, seed: int):
    rec = run_episode(sim, TASKS.get(task_name)(), FrozenReference(), ScriptedReference(), seed)
    out = rec.to_dict()
    out.pop("seconds")
    return out, sim.state().pose_vector()


@pytest.mark.parametrize("task_name", ["lift_can", "insert_HDMI", "pull_out_key"])
def test_an_episode_after_others_equals_one_on_a_reloaded_engine(task_name):
    fresh = make_sim("pybullet", engine={"keep_robot": False})
    kept = make_sim("pybullet")
    try:
        for other in ("wipe_board", "insert_tube"):  # different scenes and body counts first
            _episode(kept, other, 3)
        a, b = _episode(fresh, task_name, 7), _episode(kept, task_name, 7)
        assert a[0] == b[0]
        np.testing.assert_array_equal(a[1], b[1])
        assert kept._built.bodies == fresh._built.bodies  # the ids a fresh engine gives
    finally:
        fresh.close()
        kept.close()


def test_the_engine_is_reloaded_every_so_many_scenes(monkeypatch):
    monkeypatch.setattr(pybullet_adapter, "RELOAD_EVERY", 3)
    sim = make_sim("pybullet")
    task = TASKS.get("lift_can")()
    try:
        robots = []
        for seed in range(7):
            task.reset(sim, seed)
            robots.append(sim._scenes_since_load)
        assert robots == [0, 1, 2, 0, 1, 2, 0]
    finally:
        sim.close()
