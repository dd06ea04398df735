"""Random override lists at `harness run`, `trials` and `parity`: every one ends in exit 0
or 2 with a message, never a traceback, and nothing is written on exit 2.

What runs after validation is replaced by a stand-in (for `run`: the plan, as the real
run makes it first), so the test throws thousands of lists at the validation in seconds;
the commands' own tests run them for real."""

import dataclasses
import importlib

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from harness import cli
from harness.commandline.discovery import command_modules
from harness.pipeline.phases import Run
from harness.pipeline.plan import name_variant, plan_run

KEYS = ["tasks", "episodes", "seed", "method", "sim", "suite", "realism", "base", "protocol",
        "videos", "variant", "executor", "executor.workers", "executor.retries",
        "executor.job_timeout_s", "rollout.chunk_size", "rollout.open_loop_steps",
        "sim.control_hz", "base.perception_noise", "realism.latency_s", "method.use_z",
        "method.ram", "method.branches.groups", "method.branches", "method.train.epochs",
        "method.steps", "method.tactile", "method.budget_steps", "methods", "trials",
        "sims", "workers", "verdict", "nonsense", "method.colour", "sim.engine.bogus", "+x",
        "shard", "executor.address"]
NAMES = ["vitar", "reference", "act", "ppo_option", "sac_residual", "tactile_vla", "expert",
         "pybullet", "robosuite", "maniskill", "univtac", "physical", "nightly", "nominal",
         "smoke", "full", "serial", "processes", "remote", "scripted", "lift_can",
         "insert_hole", "simulator", "operator"]
VALUES = st.one_of(
    st.integers(-10, 10).map(str), st.floats(-2, 2, allow_nan=False).map(repr),
    st.sampled_from(["true", "false", "maybe", "null", "[]", "[lift_can]", "[lift_can,lift_can]",
                     "[reference,vitar]", "[pybullet]", "{}", "''", "[[1]]", "1e9", "-0",
                     "nan", "inf", "[lift_cn]", "x,y", "0/2", "1/1", "2/2", "-1/3", "1/0"] + NAMES),
    st.text(alphabet="abc_=[],.:{}'\" -0123", max_size=8))
OVERRIDES = st.lists(st.tuples(st.sampled_from(KEYS), VALUES).map("=".join), max_size=5)
SETTINGS = settings(max_examples=60, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


def _stand_in_run(run):
    plan_run(run.cfg)
    name_variant(run.cfg)


@pytest.fixture
def validated_only(monkeypatch):
    """Everything after validation is a stand-in."""
    monkeypatch.setattr(Run, "execute", _stand_in_run)
    for name in ("trials", "parity"):
        module = importlib.import_module(command_modules()[name])
        monkeypatch.setattr(module, "COMMAND",
                            dataclasses.replace(module.COMMAND, run=lambda cfg: 0))


@pytest.mark.parametrize("command", ["run", "trials", "parity"])
def test_random_overrides_end_in_exit_0_or_2_and_write_nothing(validated_only, tmp_path,
                                                               capsys, command):
    out = tmp_path / "out"

    @SETTINGS
    @given(OVERRIDES)
    def check(overrides):
        code = cli.main([command, *overrides, f"output_dir={out}"])
        err = capsys.readouterr().err
        assert code in (0, 2), (overrides, code, err)
        if code == 2:
            assert err.startswith("harness: ") and len(err) > 12, (overrides, err)
        assert not out.exists(), overrides

    check()
