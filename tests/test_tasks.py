"""Per-task checks, parametrised over every registered task (and every adapter)."""

import numpy as np
import pytest

from harness.rollout import observe, run_episode
from harness.tasks import TASKS
from harness.tasks.base import task_rng
from methods.reference import FrozenReference, ScriptedExpert

TASK_NAMES = TASKS.names()

# (sim, task) cells that do not reach their targets yet, each with the reason; strict, so a
# fix shows up as an unexpected pass and this list has to be updated.
KNOWN_GAPS: dict[tuple[str, str], str] = {}


@pytest.mark.parametrize("task_name", TASK_NAMES)
def test_expert_solves_a_few_seeds(adapter, task_name, request):
    reason = KNOWN_GAPS.get((adapter.name, task_name))
    if reason:
        request.applymarker(pytest.mark.xfail(reason=reason, strict=True))
    task = TASKS.get(task_name)()
    for seed in (1_000_000, 1_000_001):
        rec = run_episode(adapter, task, ScriptedExpert(), seed)
        assert rec.success, f"{task_name} seed {seed}: {rec.stop_reason} {rec.error or ''}"
        assert rec.steps < task.horizon


@pytest.mark.parametrize("task_name", TASK_NAMES)
def test_reference_returns_chunks_and_is_blind_to_contact(adapter, task_name):
    task = TASKS.get(task_name)()
    ep = task.reset(adapter, 1_000_000)
    ref = task.reference(adapter, ep, task_rng(task_name, 1_000_000, "reference"))
    obs = observe(adapter, task, ep)
    chunk = ref.act(obs)
    assert chunk.shape == (ref.chunk_size, 7) and np.all(np.isfinite(chunk))
    # Same proprioception, no contacts at all: a contact-blind policy must not care.
    obs.contacts = {"left": [], "right": []}
    ref2 = task.reference(adapter, ep, task_rng(task_name, 1_000_000, "reference"))
    np.testing.assert_array_equal(ref2.act(obs), chunk)


@pytest.mark.parametrize("task_name", TASK_NAMES)
def test_judges_are_in_range_at_the_hand_over(adapter, task_name):
    task = TASKS.get(task_name)()
    ep = task.reset(adapter, 1_000_005)
    assert not task.success(adapter, ep)
    assert task.early_stop(adapter, ep) is None
    assert 0.0 <= task.progress(adapter, ep) < 1.0


@pytest.mark.parametrize("task_name", TASK_NAMES)
def test_reference_fails_somewhere_and_succeeds_somewhere(adapter, task_name):
    """The reference must be neither hopeless nor perfect on a handful of seeds
    (the 100-seed figures are in the README; this guards against a collapse)."""
    task = TASKS.get(task_name)()
    outcomes = [run_episode(adapter, task, FrozenReference(), 1_000_000 + i).success
                for i in range(12)]
    assert any(outcomes) and not all(outcomes), outcomes
