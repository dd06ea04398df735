"""`harness nightly`: the gate sized by power covers every task of every suite; the first
night is accepted; a degraded build (a gripper weakened in the code, in every process) is
REGRESSED with exit 1 and the report in MLflow; a night whose episodes changed but are too
few is UNDERPOWERED with its own exit status. (An unchanged rerun compares as identical:
tests/test_compare.py.)"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from harness.kernel.types import EpisodeRecord
from harness.pipeline.nightly_plan import (
    Gate,
    detectable,
    night_cells,
    nightly_plan,
    powered_episodes,
)
from harness.runtime.episode.protocol import load_suite
from tests.harness_cli import harness


def outcomes(task: str, successes: int, n: int) -> list[EpisodeRecord]:
    return [EpisodeRecord(task=task, index=i, seed=i, success=i < successes, unsafe=False,
                          stop_reason="horizon", steps=1, progress=0.0, seconds=0.0)
            for i in range(n)]


def test_the_gate_covers_every_task_of_every_suite_in_every_simulator():
    plan = nightly_plan()
    cells = night_cells(plan, None, None, None)
    tasks = {(c.sim, t) for c in cells if c.entry == "reference"
             for t in load_suite(c.suite).tasks}
    every = {t for s in ("univtac", "physical") for t in load_suite(s).tasks}
    assert len(every) == 10
    assert tasks == {(sim, t) for sim in ("pybullet", "maniskill", "robosuite") for t in every}


def test_power_entries_get_the_episodes_that_find_the_stated_drops():
    gate = Gate.from_plan(nightly_plan())
    univtac = load_suite("univtac").tasks
    n = powered_episodes(gate, univtac, 0.05)
    found = detectable(gate, n, univtac, 0.05)
    assert found.task <= gate.drop_task and found.pooled <= gate.drop_pooled
    assert detectable(gate, n - 10, univtac, 0.05).task > gate.drop_task
    # an expert that always succeeds cannot churn: it needs far fewer episodes
    always = {t: outcomes(t, 100, 100) for t in univtac}
    assert powered_episodes(gate, univtac, 0.05, always) < 0.6 * n
    # the learned methods' five episodes find no single-task drop; the report says so
    assert detectable(gate, 5, univtac, 0.05).task is None


def test_nightly_refuses_unknown_names_and_settings_before_running(tmp_path):
    out = tmp_path / "out"
    for args, named in ((["entries=[refrence]"], "reference"), (["sims=[gazebo]"], "gazebo"),
                        (["suites=[univtak]"], "univtac"), (["tasks=[lift_cann]"], "lift_can"),
                        (["churn=1.5"], "churn"), (["power=0"], "power")):
        res = harness("nightly", *args, f"output_dir={out}", cwd=tmp_path)
        assert res.returncode == 2 and named in res.stderr, (args, res.stderr)
    assert not out.exists()


# the degraded build: every process (the run's and its spawned workers') starts with the
# gripper's force cap cut from 70 N, as a code change would
SITE = '''import os
from harness.kernel import robot
_defaults = list(robot.GripperModel.__init__.__defaults__)
_defaults[2] = float(os.environ["WEAK_GRIPPER_N"])
robot.GripperModel.__init__.__defaults__ = tuple(_defaults)
'''
WEAK_N = "25"
TASK = ["suites=[univtac]", "tasks=[lift_can]", "drop_pooled=0.15"]  # one task, its drop
NIGHT = ["sims=[pybullet]", "entries=[reference]", *TASK]


def degraded_env(tmp_path: Path) -> dict[str, str]:
    site = tmp_path / "degraded"
    site.mkdir(exist_ok=True)
    (site / "sitecustomize.py").write_text(SITE)
    return {"PYTHONPATH": f"{site}:{Path(__file__).resolve().parents[1]}",
            "WEAK_GRIPPER_N": WEAK_N}


@pytest.mark.slow
def test_nightly_accepts_then_catches_a_degraded_build(tmp_path):
    out = tmp_path / "out"
    first = harness("nightly", *NIGHT, f"output_dir={out}", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    assert "| pybullet | univtac | reference |" in first.stdout and "| NEW |" in first.stdout
    accepted = json.loads((out / "nightly" / "accepted.json").read_text())
    assert list(accepted) == ["pybullet/univtac/reference"]

    worse = harness("nightly", *NIGHT, f"output_dir={out}", cwd=tmp_path, isolated=True,
                    env_extra=degraded_env(tmp_path), timeout=600)
    assert worse.returncode == 1, worse.stdout[-3000:] + worse.stderr[-3000:]
    assert "| REGRESSED |" in worse.stdout and "## Changed episodes" in worse.stdout
    # the baseline stays the accepted one; the night's report is in its folder and MLflow
    assert json.loads((out / "nightly" / "accepted.json").read_text()) == accepted
    nights = sorted(p for p in (out / "nightly").iterdir() if p.is_dir())
    report = json.loads((nights[-1] / "report.json").read_text())
    cell = report["results"][0]
    assert report["regressions"] == 1 and report["exit_status"] == 1
    assert cell["verdict"] == "REGRESSED" and cell["changed"]["lift_can"]
    overall = cell["comparison"]["overall"]
    assert overall["pairs"] == cell["detectable"]["episodes"] >= 100
    assert overall["a_only"] - overall["b_only"] >= 0.1 * overall["pairs"]  # the drop's size

    from mlflow.tracking import MlflowClient

    client = MlflowClient(f"sqlite:///{out / 'mlflow.db'}")
    runs = client.search_runs([client.get_experiment_by_name("nightly_reports").experiment_id],
                              order_by=["attributes.start_time DESC"])
    assert len(runs) == 2
    assert runs[0].data.tags["verdict/pybullet/univtac/reference"] == "REGRESSED"
    assert runs[0].data.metrics["regressions"] == 1
    names = {a.path for a in client.list_artifacts(runs[0].info.run_id, "nightly")}
    assert {"nightly/report.md", "nightly/report.json"} <= names


@pytest.mark.slow
def test_a_changed_night_with_too_few_episodes_is_underpowered_not_a_pass(tmp_path):
    out = tmp_path / "out"
    few = ["sims=[pybullet]", "entries=[reference]", "suites=[physical]",
           "tasks=[wipe_board]", "drop_task=0.6", "drop_pooled=0.6"]
    assert harness("nightly", *few, f"output_dir={out}", cwd=tmp_path).returncode == 0
    res = harness("nightly", *few, "overrides=[base.perception_noise=1.5]",
                  f"output_dir={out}", cwd=tmp_path)
    assert res.returncode == 3, res.stdout[-3000:] + res.stderr[-3000:]
    assert "| UNDERPOWERED |" in res.stdout and "1 underpowered; exit status 3" in res.stdout


def test_the_night_is_estimated_by_last_nights_times(tmp_path):
    from harness.commands.nightly import estimate_minutes, last_night_seconds

    cells = night_cells(nightly_plan(), ["pybullet"], ["physical"], ["reference", "expert"])
    assert last_night_seconds(tmp_path) == {} and estimate_minutes(cells, {}) is None
    night = tmp_path / "20261224T000000"
    night.mkdir()
    night.joinpath("report.json").write_text(json.dumps({"results": [
        {"sim": "pybullet", "suite": "physical", "entry": "reference", "seconds": 90.0},
        {"sim": "pybullet", "suite": "physical", "entry": "expert", "seconds": 30.0}]}))
    last = last_night_seconds(tmp_path)
    assert estimate_minutes(cells, last) == pytest.approx(2.0)
    more = night_cells(nightly_plan(), ["pybullet"], ["univtac"], ["reference"])
    assert estimate_minutes(cells + more, last) is None  # a cell last night did not run
