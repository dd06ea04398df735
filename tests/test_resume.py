"""A run killed with SIGKILL mid-suite and resumed gives the same summary as an
uninterrupted run, with no episode run twice and one MLflow child run per task."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.harness_cli import harness

pytestmark = pytest.mark.slow

ARGS = ["tasks=[lift_can,insert_tube]", "episodes=4", "executor=serial", "seed=3",
        "progress_bar=false", "videos=0"]
COMPARED = ("episodes", "successes", "success_rate", "success_ci_low", "success_ci_high",
            "unsafe", "num_errors", "stop_reasons", "mean_progress")


def _episodes(path: Path) -> list[dict]:
    rows = [json.loads(x) for x in path.read_text().splitlines()]
    for r in rows:
        r.pop("seconds")
    return sorted(rows, key=lambda r: (r["task"], r["index"]))


def _start_killable(tmp_path: Path, args: list[str]) -> tuple[subprocess.Popen, Path]:
    """`harness run <args>` named "killed" in the background, to be SIGKILLed; its
    output_dir."""
    out = tmp_path / "out"
    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    proc = subprocess.Popen([sys.executable, "-m", "harness", "run", *args,
                             f"output_dir={out}", "run_name=killed"], cwd=tmp_path, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return proc, out


def test_sigkill_then_resume_equals_uninterrupted(tmp_path):
    proc, out = _start_killable(tmp_path, ARGS)
    journal = out / "killed" / "journal.jsonl"
    deadline = time.time() + 240
    while time.time() < deadline:  # kill once the first task is logged and the second begun
        if journal.exists() and len(journal.read_text().splitlines()) >= 5:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    killed_at = len(journal.read_text().splitlines())
    assert 5 <= killed_at < 8, f"kill came too late to test anything ({killed_at} episodes)"

    resumed = harness("run", "resume=killed", f"output_dir={out}", cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    assert f"{killed_at} of 8 episodes already journaled" in resumed.stdout
    clean = harness("run", *ARGS, f"output_dir={out}", "run_name=clean", cwd=tmp_path)
    assert clean.returncode == 0, clean.stderr

    a = json.loads((out / "killed" / "summary.json").read_text())
    b = json.loads((out / "clean" / "summary.json").read_text())
    for task in ("lift_can", "insert_tube"):
        assert {k: a["tasks"][task][k] for k in COMPARED} == \
               {k: b["tasks"][task][k] for k in COMPARED}
    assert _episodes(out / "killed" / "journal.jsonl") == _episodes(out / "clean" /
                                                                   "journal.jsonl")
    # the evaluation time counts the killed session's finished task too
    state = json.loads((out / "killed" / "run.json").read_text())
    assert state["evaluation_s"] > a["wall_seconds_this_session"]

    from mlflow.tracking import MlflowClient

    client = MlflowClient(f"sqlite:///{out / 'mlflow.db'}")
    exp = client.get_experiment_by_name("univtac")
    parent = a["mlflow"]["parent_run_id"]
    children = client.search_runs([exp.experiment_id],
                                  filter_string=f"tags.mlflow.parentRunId = '{parent}'")
    assert sorted(c.data.tags["task"] for c in children) == ["insert_tube", "lift_can"]
    assert client.get_run(parent).info.status == "FINISHED"


def test_resume_refuses_changes_to_what_is_run(tmp_path):
    out = tmp_path / "out"
    first = harness("run", "episodes=1", "tasks=[lift_can]", "executor=serial", "videos=0",
                    f"output_dir={out}", "run_name=r", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    res = harness("run", "resume=r", "method=expert", f"output_dir={out}", cwd=tmp_path)
    assert res.returncode == 2 and "cannot change: method" in res.stderr
    missing = harness("run", "resume=nope", f"output_dir={out}", cwd=tmp_path)
    assert missing.returncode == 2 and "runs under" in missing.stderr and "r" in missing.stderr


TRAINING = ["method=act", "method.demos=2", "method.steps=100", "tasks=[lift_can,insert_tube]",
            "episodes=1", "executor=serial", "progress_bar=false", "videos=0"]


def test_a_run_killed_in_training_keeps_the_tasks_it_trained(tmp_path):
    # ACT trains one task per job: a kill after the first task's training loses only the
    # second's, and the resumed run equals an uninterrupted one, tracked once
    proc, out = _start_killable(tmp_path, TRAINING)
    kept = out / "killed" / "train" / "jobs"
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None \
            and not (kept.exists() and list(kept.glob("*.pkl"))):
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert len(list(kept.glob("*.pkl"))) == 1, "the kill came after both tasks had trained"
    assert not (out / "killed" / "train" / "report.json").exists()

    resumed = harness("run", "resume=killed", f"output_dir={out}", cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    assert "1 of 2 finished before the run was stopped, kept" in resumed.stdout
    clean = harness("run", *TRAINING, f"output_dir={out}", "run_name=clean", cwd=tmp_path)
    assert clean.returncode == 0, clean.stderr
    assert _episodes(out / "killed" / "journal.jsonl") == _episodes(out / "clean" /
                                                                   "journal.jsonl")
    a = json.loads((out / "killed" / "summary.json").read_text())
    assert a["training_cost"]["reused_training_jobs"] == 1
    assert "reused_training_jobs" not in json.loads(
        (out / "clean" / "summary.json").read_text())["training_cost"]

    from mlflow.tracking import MlflowClient

    client = MlflowClient(f"sqlite:///{out / 'mlflow.db'}")
    parent = a["mlflow"]["parent_run_id"]
    names = [v.name for v in client.search_model_versions(f"run_id = '{parent}'")]
    assert sorted(names) == ["act.demos-2-steps-100.insert_tube",  # each once, though the
                             "act.demos-2-steps-100.lift_can"]     # kept one came twice
    for task in ("lift_can", "insert_tube"):  # a curve point per 50 of the 100 steps
        assert len(client.get_metric_history(parent, f"train/{task}/loss")) == 2, task
