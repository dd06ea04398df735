"""The method contract (harness/runtime/episode/method_api.py), checked for every registered
method, so a new baseline is tested the day it is registered: it declares what it is,
builds from its
settings' defaults and refuses unknown ones, learns (if it trains) from real rollouts on
training seeds, runs whole episodes through the rollout, sees only what it declares, and
gives the same episode for the same seed."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from harness.bases.scripted import ScriptedReference
from harness.kernel.catalog import METHODS
from harness.runtime.episode.method_api import Method, TrainContext
from harness.runtime.episode.rollout import run_episode
from harness.runtime.episode.simulator import make_sim
from harness.runtime.execution import executors
from harness.runtime.execution.worker import WorkerSpec
from harness.tasks import TASKS

pytestmark = pytest.mark.slow
NAMES = METHODS.names()
TASK, SEED = "lift_can", 1_000_000


@pytest.fixture(scope="module")
def sim():
    s = make_sim("pybullet")
    yield s
    s.close()


def learn(name: str, where) -> dict:
    """Train `name` with its smoke settings on one task, serially: the updates it returns."""
    cls = METHODS.get(name)
    method = cls(**cls.smoke_settings)
    spec = WorkerSpec(sim="pybullet", method=None)
    ctx = TrainContext(sim="pybullet", engine={}, control_hz=20.0, rollout={}, tasks=(TASK,),
                       seed=0, work_dir=where / "train", cache_dir=where / "cache",
                       run=lambda jobs: executors.run("serial", spec, jobs))
    return {**cls.smoke_settings, **method.learn(ctx)}


@pytest.fixture(scope="module")
def ready(tmp_path_factory):
    """Per method, the settings an evaluation worker would be built with (trained first)."""
    made: dict[str, dict] = {}

    def get(name: str) -> dict:
        if name not in made:
            cls = METHODS.get(name)
            made[name] = learn(name, tmp_path_factory.mktemp(name)) if cls.trains else {}
        return made[name]

    return get


class Seen:
    """Wraps a method and keeps what it was given at each call."""

    def __init__(self, method: Method) -> None:
        self.method, self.access, self.contacts, self.chunks = method, "never", [], []
        self.privileged, self.name = method.privileged, method.name

    def begin_episode(self, info, privileged):
        self.access = privileged
        self.method.begin_episode(info, privileged)

    def act(self, obs, base_chunk):
        self.contacts.append(sum(len(v) for v in obs.contacts.values()))
        chunk = np.asarray(self.method.act(obs, base_chunk), dtype=float)
        self.chunks.append(chunk)
        return chunk


@pytest.mark.parametrize("name", NAMES)
def test_declares_what_it_is_and_builds_from_its_defaults(name):
    cls = METHODS.get(name)
    assert issubclass(cls, Method) and cls.name == name
    assert isinstance(cls.privileged, bool) and isinstance(cls.trains, bool)
    settings = METHODS.settings(name)
    assert settings is cls.settings  # registered with the settings it reads
    if settings is not None:
        assert dataclasses.is_dataclass(settings)
        defaults = dataclasses.asdict(settings())
        cls(**defaults)
        assert cls.variant_of(defaults) is None  # the defaults are not a variant
    if cls.trains:
        assert cls.smoke_settings, "a method that trains says how to train it small"
    with pytest.raises((TypeError, ValueError), match="colour"):
        cls(colour="red")


@pytest.mark.parametrize("name", NAMES)
def test_runs_whole_episodes_and_sees_only_what_it_declares(name, sim, ready):
    seen = Seen(METHODS.get(name)(**ready(name)))
    rec = run_episode(sim, TASKS.get(TASK)(), seen, ScriptedReference(), SEED)
    assert rec.error is None, rec.error
    assert rec.steps >= 1 and len(seen.chunks) == rec.steps  # one decision per action
    assert all(c.ndim == 2 and c.shape[1] == 7 and np.isfinite(c).all() for c in seen.chunks)
    if seen.privileged:
        assert seen.access is not None and any(seen.contacts)
    else:  # what a real robot gives: no world, no raw engine contacts
        assert seen.access is None and not any(seen.contacts)


@pytest.mark.parametrize("name", NAMES)
def test_the_same_seed_gives_the_same_episode(name, sim, ready, tmp_path):
    settings = ready(name)
    if METHODS.get(name).trains:  # trained again from scratch, with the same seed
        settings = learn(name, tmp_path)
    runs = [run_episode(sim, TASKS.get(TASK)(), METHODS.get(name)(**s), ScriptedReference(),
                        SEED) for s in (ready(name), settings)]
    a, b = runs
    assert (a.success, a.stop_reason, a.steps, a.progress, a.max_slip_m) == \
        (b.success, b.stop_reason, b.steps, b.progress, b.max_slip_m)
