"""The speed benchmark's measures count what they say (benchmarks/speed.py)."""

from benchmarks.speed import TARGETS, harness_rates, targets_table
from harness.bases.scripted import ScriptedReference
from harness.checks.adapter_checks import held_block_rates
from harness.runtime.episode.rollout import run_episode
from harness.runtime.episode.simulator import make_sim
from harness.tasks import TASKS
from methods.reference import FrozenReference


def test_harness_rates_count_every_control_step_of_the_episodes():
    sim = make_sim("pybullet")
    try:
        whole, steps_alone = harness_rates(sim, "lift_can", 2)
        assert 0.0 < whole < steps_alone  # the rollout's own work is on top of the steps
        # the clock's steps are every step the adapter ran: pre-phase and policy
        task = TASKS.get("lift_can")()
        with sim.timed() as clock:
            rec = run_episode(sim, task, FrozenReference(), ScriptedReference(), 1_000_000)
        assert clock.steps == sim.step_count > rec.steps
        adapter, engine = held_block_rates(sim, 20)
        assert 0.0 < adapter < engine
    finally:
        sim.close()


def test_the_targets_table_judges_each_bound_its_way_round():
    out = {"pybullet/harness_vs_adapter": 0.9, "robosuite/harness_vs_adapter": 0.7,
           "pybullet/tactile_ms_per_step_images": 12.0, "pybullet/adapter_steps_per_s": 300.0}
    rows = targets_table(out).splitlines()
    assert "| pybullet/harness_vs_adapter | 0.90 | >= 0.85 | yes |" in rows
    assert "| robosuite/harness_vs_adapter | 0.70 | >= 0.85 | NO |" in rows
    assert "| pybullet/tactile_ms_per_step_images | 12.00 | <= 10.0 | NO |" in rows
    assert not any("adapter_steps_per_s" in r for r in rows)  # no target: not judged
    assert set(TARGETS) >= {"harness_vs_adapter", "adapter_vs_engine", "speedup_2_workers"}
