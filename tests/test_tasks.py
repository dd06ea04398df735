"""Per-task checks, parametrised over every registered task and every adapter, each task
under its suite's realism profile (the physical suite's tasks under the physical one)."""

import numpy as np
import pytest

from adapters import ADAPTERS
from harness.protocol import realism_of_task
from harness.realism import RealismProfile, load_realism
from harness.rollout import observe, run_episode
from harness.tasks import TASKS
from harness.tasks.base import task_rng
from methods.reference import FrozenReference, ScriptedExpert

TASK_NAMES = TASKS.names()
SIM_NAMES = ADAPTERS.names()
CELLS = [(s, t) for s in SIM_NAMES for t in TASK_NAMES]

# (sim, task) cells that do not reach their targets yet, each with the reason; strict, so a
# fix shows up as an unexpected pass and this list has to be updated.
KNOWN_GAPS: dict[tuple[str, str], str] = {}


@pytest.fixture(scope="module")
def make_sim():
    """One adapter per (simulator, realism profile), shared by the module's tests."""
    made = {}

    def get(sim_name: str, task_name: str):
        profile = realism_of_task(task_name)
        if (sim_name, profile) not in made:
            realism = RealismProfile.from_dict(load_realism(profile))
            made[(sim_name, profile)] = ADAPTERS.get(sim_name)(realism.adapter_config(20.0, {}))
        return made[(sim_name, profile)]

    yield get
    for sim in made.values():
        sim.close()


@pytest.mark.parametrize("sim_name,task_name", CELLS)
def test_expert_solves_a_few_seeds(make_sim, sim_name, task_name, request):
    reason = KNOWN_GAPS.get((sim_name, task_name))
    if reason:
        request.applymarker(pytest.mark.xfail(reason=reason, strict=True))
    sim, task = make_sim(sim_name, task_name), TASKS.get(task_name)()
    for seed in (1_000_000, 1_000_001):
        rec = run_episode(sim, task, ScriptedExpert(), seed)
        assert rec.success, f"{task_name} seed {seed}: {rec.stop_reason} {rec.error or ''}"
        assert rec.steps < task.horizon


@pytest.mark.parametrize("sim_name,task_name", CELLS)
def test_reference_returns_chunks_and_is_blind_to_contact(make_sim, sim_name, task_name):
    sim, task = make_sim(sim_name, task_name), TASKS.get(task_name)()
    ep = task.reset(sim, 1_000_000)
    ref = task.reference(sim, ep, task_rng(task_name, 1_000_000, "reference"))
    obs = observe(sim, task, ep)
    chunk = ref.act(obs)
    assert chunk.shape == (ref.chunk_size, 7) and np.all(np.isfinite(chunk))
    # Same proprioception, no contacts at all: a contact-blind policy must not care.
    obs.contacts = {"left": [], "right": []}
    ref2 = task.reference(sim, ep, task_rng(task_name, 1_000_000, "reference"))
    np.testing.assert_array_equal(ref2.act(obs), chunk)


@pytest.mark.parametrize("sim_name,task_name", CELLS)
def test_judges_are_in_range_at_the_hand_over(make_sim, sim_name, task_name):
    sim, task = make_sim(sim_name, task_name), TASKS.get(task_name)()
    ep = task.reset(sim, 1_000_005)
    assert not task.success(sim, ep)
    assert task.early_stop(sim, ep) is None
    assert 0.0 <= task.progress(sim, ep) < 1.0


@pytest.mark.parametrize("sim_name,task_name", CELLS)
def test_reference_fails_somewhere_and_succeeds_somewhere(make_sim, sim_name, task_name):
    """The reference must be neither hopeless nor perfect on a handful of seeds
    (the 100-seed figures are in the README; this guards against a collapse)."""
    sim, task = make_sim(sim_name, task_name), TASKS.get(task_name)()
    outcomes = [run_episode(sim, task, FrozenReference(), 1_000_000 + i).success
                for i in range(16)]
    assert any(outcomes) and not all(outcomes), outcomes


def test_every_task_is_in_a_suite():
    from harness.protocol import load_suite, suite_names

    listed = {t for s in suite_names() for t in load_suite(s).tasks}
    assert listed == set(TASK_NAMES)
    assert len(load_suite("univtac").tasks) == 7 and len(load_suite("physical").tasks) == 3
